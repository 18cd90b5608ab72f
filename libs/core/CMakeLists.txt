dancecraft_library(core
  SOURCES src/error.cpp src/file_io.cpp src/data_path.cpp src/math.cpp src/mapped_file.cpp src/safetensors.cpp
  DEPS Eigen3::Eigen
  PRIVATE_DEPS ZLIB::ZLIB nlohmann_json::nlohmann_json)
target_compile_definitions(dancecraft_core PRIVATE
  DANCECRAFT_DEFAULT_DATA="${DANCECRAFT_DEFAULT_DATA}")

dancecraft_tests(core
  SOURCES test/file_io_test.cpp test/math_test.cpp test/data_path_test.cpp test/mapped_file_test.cpp test/safetensors_test.cpp
  DEPS dancecraft::core ZLIB::ZLIB)
