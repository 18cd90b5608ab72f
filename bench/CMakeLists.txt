# Benchmarks print a table, or JSON with --json. They are not tests: run them by hand
# (see docs/motion.md for the figures they produced).
add_executable(bench_library library_bench.cpp)
target_link_libraries(bench_library PRIVATE dancecraft::motion nlohmann_json::nlohmann_json)
target_compile_definitions(bench_library PRIVATE DANCECRAFT_DEFAULT_DATA="${DANCECRAFT_DEFAULT_DATA}")
dancecraft_warnings(bench_library)
