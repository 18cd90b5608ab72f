# One transition (65 + 30 + 65) on one thread: network, ablation and SLERP fallback.
# Its full-decoder baseline reaches into the network's torch module, as the tests do.
dancecraft_bench(bench_transition_cost SOURCES transition_cost_bench.cpp
                 DEPS dancecraft::inbetween_train dancecraft::inbetween_internal)
