# Benchmarks print a table, or JSON with --json. They are not tests: run them by hand
# (see docs/motion.md for the figures they produced).
add_executable(bench_library library_bench.cpp)
target_link_libraries(bench_library PRIVATE dancecraft::motion nlohmann_json::nlohmann_json)
target_compile_definitions(bench_library PRIVATE DANCECRAFT_DEFAULT_DATA="${DANCECRAFT_DEFAULT_DATA}")
dancecraft_warnings(bench_library)

# Tempo against its peers on the audio corpus (docs/audio-corpus.md).
add_subdirectory(tempo)

# YAMNet front end and network per patch, against naive-loop and Eigen-GEMM baselines.
add_executable(bench_yamnet yamnet_bench.cpp)
target_link_libraries(bench_yamnet PRIVATE dancecraft::analysis nlohmann_json::nlohmann_json)
dancecraft_warnings(bench_yamnet)

# BeatNet features, CRNN and the two DBN decoders (per frame / per 3 s window).
add_executable(bench_beatnet beatnet_bench.cpp)
target_link_libraries(bench_beatnet PRIVATE dancecraft::analysis nlohmann_json::nlohmann_json)
dancecraft_warnings(bench_beatnet)

# Music type (none / slow / fast) on the corpus' held-out split: trained head vs rule vs no YAMNet.
add_executable(bench_musictype musictype/musictype_bench.cpp)
target_link_libraries(bench_musictype PRIVATE dancecraft::analysis dancecraft::analysis_train dancecraft::audio nlohmann_json::nlohmann_json)
dancecraft_warnings(bench_musictype)

# TempoTracker options on cached BeatNet activations of the corpus (tune on train, check heldout).
add_executable(bench_tempo_tune tempo_tune.cpp)
target_link_libraries(bench_tempo_tune PRIVATE dancecraft::analysis dancecraft::analysis_train dancecraft::audio nlohmann_json::nlohmann_json)
target_compile_definitions(bench_tempo_tune PRIVATE DANCECRAFT_TUNE_BUILD_DIR="${CMAKE_BINARY_DIR}")
dancecraft_warnings(bench_tempo_tune)

# One transition (65 + 30 + 65) on one thread: network, ablation and SLERP fallback.
add_executable(bench_transition_cost inbetween/transition_cost_bench.cpp)
# Its full-decoder baseline reaches into the network's torch module, as the tests do.
target_link_libraries(bench_transition_cost PRIVATE dancecraft::inbetween_train dancecraft::inbetween_internal
                      nlohmann_json::nlohmann_json)
dancecraft_warnings(bench_transition_cost)

# The synthesizer's cost per frame and per hop, live mode, network vs SLERP fallback.
add_executable(bench_synth_cost dance/synth_cost_bench.cpp)
target_link_libraries(bench_synth_cost PRIVATE dancecraft::synth nlohmann_json::nlohmann_json)
dancecraft_warnings(bench_synth_cost)

# Beat-align score of our dances (sync on/off) next to the real Dance-with-Melody dances.
add_executable(bench_beat_align dance/beat_align_bench.cpp)
target_link_libraries(bench_beat_align PRIVATE dancecraft::synth dancecraft::audio nlohmann_json::nlohmann_json)
dancecraft_warnings(bench_beat_align)

# Coverage of the dance clips (paper Fig. 5): tempos 80-160 BPM, N transitions each.
add_executable(bench_coverage dance/coverage_bench.cpp)
target_link_libraries(bench_coverage PRIVATE dancecraft::synth dancecraft::preview nlohmann_json::nlohmann_json)
dancecraft_warnings(bench_coverage)

# Seam quality: acceleration and jerk at transition seams against the mocap, and foot skating.
add_executable(bench_seams dance/seam_bench.cpp)
target_link_libraries(bench_seams PRIVATE dancecraft::synth nlohmann_json::nlohmann_json)
dancecraft_warnings(bench_seams)

# Viewer load on one gathering (loopback): runs `dancecraft serve` as a child process.
add_executable(bench_gathering gathering/gathering_bench.cpp gathering/faults.cpp)
target_link_libraries(bench_gathering PRIVATE dancecraft::server Boost::headers Threads::Threads nlohmann_json::nlohmann_json)
dancecraft_warnings(bench_gathering)
add_executable(bench_load load/load_bench.cpp)
target_link_libraries(bench_load PRIVATE dancecraft::server Boost::headers Threads::Threads nlohmann_json::nlohmann_json)
dancecraft_warnings(bench_load)
# Viewers under attack (issue 25): slowloris, sockets that never read, audio floods, session
# names, big GET/HEAD, each from a process of its own, side by side with the calm baseline.
add_executable(bench_attack attack/attack_bench.cpp attack/attacks.cpp)
target_link_libraries(bench_attack PRIVATE dancecraft::server Boost::headers Threads::Threads nlohmann_json::nlohmann_json)
dancecraft_warnings(bench_attack)

# Reaction to music start/stop/tempo change, and diversity between seeds.
add_executable(bench_reaction dance/reaction_bench.cpp)
target_link_libraries(bench_reaction PRIVATE dancecraft::synth dancecraft::audio nlohmann_json::nlohmann_json)
dancecraft_warnings(bench_reaction)

# The song locator behind authored routines: locate accuracy, delay, false matches, cost.
add_executable(bench_routines dance/routines_bench.cpp)
target_link_libraries(bench_routines PRIVATE dancecraft::analysis dancecraft::audio nlohmann_json::nlohmann_json)
dancecraft_warnings(bench_routines)

# Song cuts: how soon the analyzer's change scores notice one song cut into another, and how
# often they rise inside one song (corpus pairs and the shared charted songs).
add_executable(bench_song_cut song_cut_bench.cpp)
target_link_libraries(bench_song_cut PRIVATE dancecraft::analysis dancecraft::analysis_train dancecraft::audio nlohmann_json::nlohmann_json)
target_include_directories(bench_song_cut PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
dancecraft_warnings(bench_song_cut)

# Whether the dancer settles (issue 26): dancing share, jumps a minute, segment lengths and
# false cuts per category of the corpus' split, with and without the presence gate.
add_executable(bench_settle dance/settle_bench.cpp)
target_link_libraries(bench_settle PRIVATE dancecraft::synth dancecraft::analysis_train dancecraft::audio nlohmann_json::nlohmann_json Threads::Threads)
dancecraft_warnings(bench_settle)
