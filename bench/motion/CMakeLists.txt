# Library build and load times, retarget quality against two baselines, twist and facing.
dancecraft_bench(bench_library SOURCES library_bench.cpp DEPS dancecraft::motion)
target_compile_definitions(bench_library PRIVATE DANCECRAFT_DEFAULT_DATA="${DANCECRAFT_DEFAULT_DATA}")
# Library file versions 1 and 2: size, save and load time, and the error version 2 adds.
dancecraft_bench(bench_library_format SOURCES library_format_bench.cpp DEPS dancecraft::motion)
