cmake_minimum_required(VERSION 3.25)
project(dancecraft VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(DANCECRAFT_WERROR "Treat warnings as errors" OFF)
option(DANCECRAFT_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(DANCECRAFT_TESTS "Build tests" ON)

# The analyzer's networks run in float on Eigen; AVX2/FMA make them several times faster.
# Binaries are built on the machine that runs them (scripts/build.sh), so `native` is safe.
option(DANCECRAFT_NATIVE "Compile for this machine's CPU (-march=native)" ON)
if(DANCECRAFT_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native DANCECRAFT_HAS_MARCH_NATIVE)
  if(DANCECRAFT_HAS_MARCH_NATIVE)
    # Without AVX-512: GCC 12 raises false -Wmaybe-uninitialized warnings inside Eigen's
    # AVX-512 kernels, and on the 2-core machines here 256-bit vectors are as fast.
    add_compile_options(-march=native -mno-avx512f)
  endif()
endif()

include(cmake/Warnings.cmake)
include(cmake/Dependencies.cmake)

# Where the shared data lives when neither --data nor DANCECRAFT_DATA says otherwise.
set(DANCECRAFT_DEFAULT_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Default data folder")

if(DANCECRAFT_TESTS)
  enable_testing()
  include(GoogleTest)
endif()

add_subdirectory(libs/core)
add_subdirectory(libs/motion)
add_subdirectory(libs/audio)
add_subdirectory(libs/analysis)
add_subdirectory(libs/analysis_train)
add_subdirectory(libs/inbetween)
add_subdirectory(libs/inbetween_train)
add_subdirectory(libs/synth)
add_subdirectory(libs/server)
add_subdirectory(libs/preview)
add_subdirectory(tools/dancecraft)
add_subdirectory(bench)
# The web client's unit tests (node --test) run with the rest under ctest.
find_program(NODE_EXECUTABLE node)
if(DANCECRAFT_TESTS AND NODE_EXECUTABLE)
  add_test(NAME web.unit COMMAND ${NODE_EXECUTABLE} --test WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}/web)
  # The page in headless Chromium against `dancecraft serve`, on a library built for it.
  find_program(CHROMIUM_EXECUTABLE NAMES chromium chromium-browser)
  if(CHROMIUM_EXECUTABLE AND EXISTS ${CMAKE_SOURCE_DIR}/web/node_modules/playwright-core)
    add_test(NAME web.library COMMAND dancecraft library build --out ${CMAKE_BINARY_DIR}/web-test-library.dclib)
    set_tests_properties(web.library PROPERTIES FIXTURES_SETUP web_library TIMEOUT 300)
    add_test(NAME web.kiosk
             COMMAND ${NODE_EXECUTABLE} browser-test/kiosk.mjs $<TARGET_FILE:dancecraft>
                     ${DANCECRAFT_DEFAULT_DATA}/audio-examples/latin_tango_macleod_tango_de_manzana_first120s.ogg
                     ${CMAKE_BINARY_DIR}/kiosk.png --library ${CMAKE_BINARY_DIR}/web-test-library.dclib
             WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}/web)
    set_tests_properties(web.kiosk PROPERTIES FIXTURES_REQUIRED web_library TIMEOUT 200 RUN_SERIAL TRUE)
    # A fake microphone: 20 s of the tango, then 15 s of silence.
    add_test(NAME web.mic_wav
             COMMAND dancecraft convert-audio
                     ${DANCECRAFT_DEFAULT_DATA}/audio-examples/latin_tango_macleod_tango_de_manzana_first120s.ogg
                     -o ${CMAKE_BINARY_DIR}/web-test-mic.wav --start 20 --seconds 20 --then-silence 15)
    set_tests_properties(web.mic_wav PROPERTIES FIXTURES_SETUP web_mic)
    add_test(NAME web.microphone
             COMMAND ${NODE_EXECUTABLE} browser-test/microphone.mjs $<TARGET_FILE:dancecraft>
                     ${CMAKE_BINARY_DIR}/web-test-mic.wav ${CMAKE_BINARY_DIR}/microphone.png
                     --library ${CMAKE_BINARY_DIR}/web-test-library.dclib
             WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}/web)
    set_tests_properties(web.microphone PROPERTIES FIXTURES_REQUIRED "web_library;web_mic" TIMEOUT 200 RUN_SERIAL TRUE)
    # An authored routine end to end: the tango from its 26 s mark, served with the repo's
    # routines; the HUD names the routine during its range and the camera keeps the dancer in view.
    add_test(NAME web.routine_wav
             COMMAND dancecraft convert-audio
                     ${DANCECRAFT_DEFAULT_DATA}/audio-examples/latin_tango_macleod_tango_de_manzana_first120s.ogg
                     -o ${CMAKE_BINARY_DIR}/web-test-routine.wav --start 26 --seconds 30)
    set_tests_properties(web.routine_wav PROPERTIES FIXTURES_SETUP web_routine)
    add_test(NAME web.routine
             COMMAND ${NODE_EXECUTABLE} browser-test/routine.mjs $<TARGET_FILE:dancecraft>
                     ${CMAKE_BINARY_DIR}/web-test-routine.wav ${CMAKE_SOURCE_DIR}/routines ${CMAKE_BINARY_DIR}/routine.png
                     --library ${CMAKE_BINARY_DIR}/web-test-library.dclib
             WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}/web)
    set_tests_properties(web.routine PROPERTIES FIXTURES_REQUIRED "web_library;web_routine" TIMEOUT 200 RUN_SERIAL TRUE)
    # A fake camera showing a QR code, a USB scanner typing, and junk codes.
    add_test(NAME web.qr
             COMMAND ${NODE_EXECUTABLE} browser-test/qr.mjs $<TARGET_FILE:dancecraft> ${CMAKE_BINARY_DIR}/qr.png
                     --library ${CMAKE_BINARY_DIR}/web-test-library.dclib
             WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}/web)
    set_tests_properties(web.qr PROPERTIES FIXTURES_REQUIRED web_library TIMEOUT 200 RUN_SERIAL TRUE)
    # Body shape: arms kept out of the torso on three avatars and a wider variant of each.
    add_test(NAME web.body
             COMMAND ${NODE_EXECUTABLE} bench/body-shape.mjs $<TARGET_FILE:dancecraft>
                     ${DANCECRAFT_DEFAULT_DATA}/audio-examples/latin_tango_macleod_tango_de_manzana_first120s.ogg
                     --library ${CMAKE_BINARY_DIR}/web-test-library.dclib
                     --only godette.vrm,rpm-brunette-tpose.glb,m2m-quaternius-female.glb --widen 1,1.3 --check
             WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}/web)
    set_tests_properties(web.body PROPERTIES FIXTURES_REQUIRED web_library TIMEOUT 200 RUN_SERIAL TRUE)
    # `dancecraft dance -o x.glb` on the mannequin and three avatars (Mixamo-named, VRM 0.x
    # facing -Z, meshopt-compressed), played by three.js' own loader: a sheet of poses.
    add_test(NAME web.glb_export
             COMMAND ${NODE_EXECUTABLE} browser-test/glb-sheet.mjs $<TARGET_FILE:dancecraft>
                     ${DANCECRAFT_DEFAULT_DATA}/audio-examples/latin_samba_brid_M4-01-SA.flac
                     ${CMAKE_BINARY_DIR}/glb-sheet.png --library ${CMAKE_BINARY_DIR}/web-test-library.dclib
                     ${DANCECRAFT_DEFAULT_DATA}/avatars/rpm-brunette-tpose.glb
                     ${DANCECRAFT_DEFAULT_DATA}/avatars/godette.vrm
                     ${DANCECRAFT_DEFAULT_DATA}/avatars/valid-asian-f1-casual.glb
             WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}/web)
    set_tests_properties(web.glb_export PROPERTIES FIXTURES_REQUIRED web_library TIMEOUT 200 RUN_SERIAL TRUE)
    # Every avatar of the server's list (the 18 shared ones) loads and dances as the canonical
    # skeleton does: limbs aligned at rest, following the dance, moving; a contact sheet.
    add_test(NAME web.avatars
             COMMAND ${NODE_EXECUTABLE} browser-test/avatars.mjs $<TARGET_FILE:dancecraft>
                     ${DANCECRAFT_DEFAULT_DATA}/audio-examples/latin_tango_macleod_tango_de_manzana_first120s.ogg
                     ${CMAKE_BINARY_DIR}/avatars-sheet.png --library ${CMAKE_BINARY_DIR}/web-test-library.dclib
             WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}/web)
    set_tests_properties(web.avatars PROPERTIES FIXTURES_REQUIRED web_library TIMEOUT 300 RUN_SERIAL TRUE)
    # The whole dancer in the picture on a 9:16 kiosk, a 16:9 screen and a phone, for six
    # avatars from the bunny to the orc: no frame with any part outside (framing.js), side by
    # side with the framing before issue 27.
    add_test(NAME web.framing
             COMMAND ${NODE_EXECUTABLE} browser-test/framing.mjs $<TARGET_FILE:dancecraft>
                     ${DANCECRAFT_DEFAULT_DATA}/audio-examples/latin_tango_macleod_tango_de_manzana_first120s.ogg
                     ${CMAKE_BINARY_DIR} --library ${CMAKE_BINARY_DIR}/web-test-library.dclib --seconds 4
             WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}/web)
    set_tests_properties(web.framing PROPERTIES FIXTURES_REQUIRED web_library TIMEOUT 560 RUN_SERIAL TRUE)
    # The README's screen recording (browser-test/record.mjs), 2 s of it: the kiosk page taped
    # dancing the tango, drawn frame by frame at 12 fps, a GIF and a WebM through ffmpeg (which
    # scripts/setup.sh installs), read back with every frame at the size and rate asked for.
    find_program(FFMPEG_EXECUTABLE ffmpeg)
    if(FFMPEG_EXECUTABLE)
      add_test(NAME web.recording
               COMMAND ${NODE_EXECUTABLE} browser-test/record.mjs --dancecraft $<TARGET_FILE:dancecraft>
                       --song ${DANCECRAFT_DEFAULT_DATA}/audio-examples/latin_tango_macleod_tango_de_manzana_first120s.ogg
                       --library ${CMAKE_BINARY_DIR}/web-test-library.dclib --ffmpeg ${FFMPEG_EXECUTABLE}
                       --out ${CMAKE_BINARY_DIR}/recording.gif --seconds 2 --lead 1 --check
               WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}/web)
      set_tests_properties(web.recording PROPERTIES FIXTURES_REQUIRED web_library TIMEOUT 120 RUN_SERIAL TRUE)
    endif()
    # A gathering over NATS (issue 8): nats-server on loopback, one conductor, three edges and
    # 300 viewers spread over them; every viewer must get every frame, in order. Then the faults:
    # late joiners start within a frame interval, an edge killed under 100 viewers costs them
    # under 1 s and no frame, NATS killed and restarted leaves the conductor's viewers alone.
    # With --auth (issue 25) NATS has users with per-subject permissions: frames only from the
    # conductor, announcements only from edges; a stranger's edge is refused, and no process
    # prints a password.
    find_program(NATS_SERVER_EXECUTABLE nats-server PATHS /usr/sbin /usr/bin)
    if(NATS_SERVER_EXECUTABLE)
      add_test(NAME gathering.integration
               COMMAND bench_gathering --cli $<TARGET_FILE:dancecraft> --nats-server ${NATS_SERVER_EXECUTABLE}
                       --library ${CMAKE_BINARY_DIR}/web-test-library.dclib --edges 3 --viewers 300 --seconds 5 --faults
                       --auth --check)
      set_tests_properties(gathering.integration PROPERTIES FIXTURES_REQUIRED web_library TIMEOUT 200 RUN_SERIAL TRUE)
      # The conductor killed and restarted under a viewer on an edge, in the browser.
      add_test(NAME web.gathering
               COMMAND ${NODE_EXECUTABLE} browser-test/gathering.mjs $<TARGET_FILE:dancecraft> ${NATS_SERVER_EXECUTABLE}
                       ${DANCECRAFT_DEFAULT_DATA}/audio-examples/latin_tango_macleod_tango_de_manzana_first120s.ogg
                       --library ${CMAKE_BINARY_DIR}/web-test-library.dclib
               WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}/web)
      set_tests_properties(web.gathering PROPERTIES FIXTURES_REQUIRED web_library TIMEOUT 200 RUN_SERIAL TRUE)
    endif()
  endif()
endif()
if(DANCECRAFT_FUZZ)
  add_subdirectory(fuzz)
endif()

# Runtime apart from offline (cmake/LinkGraph.cmake): the graph as configured, and a check
# that no runtime stage links training, corpus or benchmark code; the second test shows that
# the check fails on a graph where one does.
include(cmake/LinkGraph.cmake)
dancecraft_write_link_graph(${CMAKE_BINARY_DIR}/link-graph.txt)
if(DANCECRAFT_TESTS)
  add_test(NAME build.runtime_links_no_offline
           COMMAND ${CMAKE_COMMAND} -DGRAPH=${CMAKE_BINARY_DIR}/link-graph.txt
                   "-DRUNTIME=${DANCECRAFT_RUNTIME_LIBRARIES}" "-DOFFLINE=${DANCECRAFT_OFFLINE_LIBRARIES}"
                   -P ${CMAKE_SOURCE_DIR}/cmake/CheckRuntimeLinks.cmake)
  file(WRITE ${CMAKE_BINARY_DIR}/link-graph-bad.txt "server: synth inbetween_train core\n")
  add_test(NAME build.runtime_link_check_catches_offline
           COMMAND ${CMAKE_COMMAND} -DGRAPH=${CMAKE_BINARY_DIR}/link-graph-bad.txt "-DRUNTIME=server"
                   "-DOFFLINE=${DANCECRAFT_OFFLINE_LIBRARIES}" -P ${CMAKE_SOURCE_DIR}/cmake/CheckRuntimeLinks.cmake)
  set_tests_properties(build.runtime_link_check_catches_offline PROPERTIES
                       PASS_REGULAR_EXPRESSION "server links inbetween_train")
endif()
