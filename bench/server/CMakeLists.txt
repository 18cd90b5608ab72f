# Viewer load on one gathering (loopback): runs `dancecraft serve` as a child process.
dancecraft_bench(bench_gathering SOURCES gathering_bench.cpp faults.cpp
                 DEPS dancecraft::server Boost::headers Threads::Threads)
dancecraft_bench(bench_load SOURCES load_bench.cpp DEPS dancecraft::server Boost::headers Threads::Threads)
# Viewers under attack (issue 25): slowloris, sockets that never read, audio floods, session
# names, big GET/HEAD, each from a process of its own, side by side with the calm baseline.
dancecraft_bench(bench_attack SOURCES attack_bench.cpp attacks.cpp
                 DEPS dancecraft::server Boost::headers Threads::Threads)
