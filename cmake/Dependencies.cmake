# Every dependency comes from Debian packages installed by scripts/setup.sh.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(ZLIB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
# The library file's clips are zstd-compressed (Debian's libzstd-dev).
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
if(DANCECRAFT_TESTS)
  find_package(GTest REQUIRED)
endif()
find_package(TinyGLTF REQUIRED)
find_package(meshoptimizer REQUIRED)
find_package(tinyxml2 REQUIRED)
pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)
pkg_check_modules(SOXR REQUIRED IMPORTED_TARGET soxr)
pkg_check_modules(EBUR128 REQUIRED IMPORTED_TARGET libebur128)
pkg_check_modules(FFTW3F REQUIRED IMPORTED_TARGET fftw3f)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
# Audio fingerprints (song identification for authored routines): Debian's libchromaprint-dev.
pkg_check_modules(CHROMAPRINT REQUIRED IMPORTED_TARGET libchromaprint)
# Sound-device capture is optional: without PulseAudio's headers `--audio device` is refused.
pkg_check_modules(PULSE_SIMPLE IMPORTED_TARGET libpulse-simple)
# The transition network trains and runs on libtorch (Debian's libtorch-dev, CPU).
find_package(Torch REQUIRED)
# The server: Boost.Beast/Asio (header-only, Debian's libboost-dev) on threads.
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
# TLS for https/wss (serve --tls-cert) and the operator's random token: Debian's OpenSSL.
find_package(OpenSSL REQUIRED)
# Avatars by URL are fetched with libcurl (Debian's libcurl4-openssl-dev).
pkg_check_modules(CURL REQUIRED IMPORTED_TARGET libcurl)
# NATS (libnats, core pub/sub): a gathering fanned out over edge processes (issue 8).
pkg_check_modules(NATS REQUIRED IMPORTED_TARGET libnats)
