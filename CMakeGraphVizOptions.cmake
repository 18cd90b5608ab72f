# What `cmake --graphviz` draws (scripts/draw_link_graph.sh): the project's libraries and the
# CLI, not the tests, benches, fuzzers or external libraries.
set(GRAPHVIZ_EXTERNAL_LIBS FALSE)
set(GRAPHVIZ_GENERATE_PER_TARGET FALSE)
set(GRAPHVIZ_GENERATE_DEPENDERS FALSE)
set(GRAPHVIZ_IGNORE_TARGETS ".*_test$" "^bench_" "^dancecraft_bench_" "_fuzz$" "^gtest" "^gmock")
