dancecraft_library(motion
  SOURCES
    src/skeleton.cpp src/motion.cpp src/forward_kinematics.cpp
    src/bvh_import.cpp src/bvh_export.cpp
  DEPS dancecraft::core)

dancecraft_tests(motion
  SOURCES
    test/skeleton_test.cpp test/forward_kinematics_test.cpp test/bvh_test.cpp
  DEPS dancecraft::motion)
