# The synthesizer's cost per frame and per hop, live mode, network vs SLERP fallback.
dancecraft_bench(bench_synth_cost SOURCES synth_cost_bench.cpp DEPS dancecraft::synth)

# Beat-align score of our dances (sync on/off) next to the real Dance-with-Melody dances.
dancecraft_bench(bench_beat_align SOURCES beat_align_bench.cpp DEPS dancecraft::synth dancecraft::audio)

# Coverage of the dance clips (paper Fig. 5): tempos 80-160 BPM, N transitions each.
dancecraft_bench(bench_coverage SOURCES coverage_bench.cpp DEPS dancecraft::synth dancecraft::preview)

# Seam quality: acceleration and jerk at transition seams against the mocap, and foot skating.
dancecraft_bench(bench_seams SOURCES seam_bench.cpp DEPS dancecraft::synth)

# Reaction to music start/stop/tempo change, and diversity between seeds.
dancecraft_bench(bench_reaction SOURCES reaction_bench.cpp DEPS dancecraft::synth dancecraft::audio)

# Whether the dancer settles (issue 26): dancing share, jumps a minute, segment lengths and
# false cuts per category of the corpus' split, with and without the presence gate.
dancecraft_bench(bench_settle SOURCES settle_bench.cpp
                 DEPS dancecraft::synth dancecraft::analysis_train dancecraft::audio Threads::Threads)
