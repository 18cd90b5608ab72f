#pragma once
// The fault cases of a gathering (issue 8), measured on loopback by bench_gathering --faults:
//  - late joiners: time from a viewer's handshake to its first and second frame, on an edge
//    that keeps recent frames and, side by side, on one that keeps none (--keep-frames 0);
//  - an edge killed under its viewers: each reconnects to another edge with ?since= its last
//    sequence, as the page does; silence (last frame before, first after) and frames missed;
//  - NATS killed and restarted under everything: the conductor's own viewers (a kiosk) must
//    not notice; edge viewers keep their sockets and get frames again once NATS is back;
//  - the conductor killed, and a new one started: edge viewers keep their sockets and follow
//    the new conductor's stream (which starts again at sequence 0) once it dances.
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace dancecraft::bench {

struct FaultSetup {
  unsigned short conductor = 0;  // the conductor's port (direct viewers)
  unsigned short keeping = 0;    // an edge that keeps recent frames (the default)
  unsigned short forgetful = 0;  // an edge started with --keep-frames 0
  unsigned short doomed = 0;     // an edge the bench kills
  std::function<void()> kill_doomed;
  std::function<void()> kill_nats,
      restart_nats;  // neither may block: the bench's viewers wait meanwhile
  std::function<void()> kill_conductor,
      restart_conductor;  // restart blocks until it listens (run on a thread)
  int joiners = 50, failover_viewers = 100, nats_viewers = 100;
  double nats_outage_s = 2.0;
};

struct FaultChecks {
  bool ok = true;
  std::vector<std::string> failures;
};

// Runs the four cases in order; prints a table per case (or adds them to `json`), and says
// in `checks` which of the bounds a run broke.
void run_faults(const FaultSetup& setup, bool print_tables, nlohmann::json& json,
                FaultChecks& checks);

}  // namespace dancecraft::bench
