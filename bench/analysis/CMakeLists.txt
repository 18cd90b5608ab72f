# TempoTracker and metre options on cached BeatNet activations of the corpus (tune on train,
# check heldout once).
dancecraft_bench(bench_tempo_tune SOURCES tempo_tune.cpp
                 DEPS dancecraft::analysis dancecraft::analysis_train dancecraft::audio)
target_compile_definitions(bench_tempo_tune PRIVATE DANCECRAFT_TUNE_BUILD_DIR="${CMAKE_BINARY_DIR}")

# Tempo against its peers on the audio corpus (docs/audio-corpus.md).
add_subdirectory(tempo)

# YAMNet front end and network per patch, against naive-loop and Eigen-GEMM baselines.
dancecraft_bench(bench_yamnet SOURCES yamnet_bench.cpp DEPS dancecraft::analysis)

# BeatNet features, CRNN and the two DBN decoders (per frame / per 3 s window).
dancecraft_bench(bench_beatnet SOURCES beatnet_bench.cpp DEPS dancecraft::analysis)

# Music type (none / slow / fast) on the corpus' held-out split: trained head vs rule vs no YAMNet.
dancecraft_bench(bench_musictype SOURCES musictype_bench.cpp
                 DEPS dancecraft::analysis dancecraft::analysis_train dancecraft::audio)

# Song cuts: how soon the analyzer's change scores notice one song cut into another, and how
# often they rise inside one song (corpus pairs and the shared charted songs).
dancecraft_bench(bench_song_cut SOURCES song_cut_bench.cpp
                 DEPS dancecraft::analysis dancecraft::analysis_train dancecraft::audio)

# The song locator behind authored routines: locate accuracy, delay, false matches, cost.
dancecraft_bench(bench_routines SOURCES routines_bench.cpp DEPS dancecraft::analysis dancecraft::audio)
