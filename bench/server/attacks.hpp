#pragma once
// The attacks of issue 25 on `dancecraft serve`, each run by bench_attack in a process of its
// own (the bench re-executes itself with --attacker), so the attacker's loop never shares a
// thread with the viewers it is measured against. One Asio thread per attacker, paced by
// timers (no busy loop): on a 2-core machine it must leave the server and the viewers the
// CPU a stranger on the same machine would.
//   slowloris       2,000 connections that send half a request, then a header byte every 3 s
//   noread          500 viewer sockets that upgrade and never read (4 KiB receive buffers)
//   audio-stranger  audio on /ws/audio at 20x real time, no token
//   audio-operator  the same on the operator's own socket (its token): the pacing case
//   sessions        100 new ?session= names a second, each on /ws and on /api/status
//   bigget          GET/HEAD of the largest avatar and of /api/export.bvh: hoarders that never
//                   read (20 new a second), slow readers (1 KiB / 200 ms), and keep-alive
//                   hammers that ask again as soon as they are answered (bigget-hammer and
//                   bigget-hoard: the hammers alone, the hoarders and slow readers alone)
// Every try is tallied by how it ended: an HTTP status, a WebSocket upgrade (accepted), a
// close code from the server, a connection the server closed or reset, one still held open
// at the end (the attack holding a resource), or a connection never made.
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

namespace dancecraft::bench {

// kBigGetHammer and kBigGetHoard are bigget's two halves, apart (only with --only): which
// of them hurts.
enum class Attack {
  kNone,
  kSlowloris,
  kNoRead,
  kAudioStranger,
  kAudioOperator,
  kSessionSpam,
  kBigGet,
  kBigGetHammer,
  kBigGetHoard
};

std::string_view attack_name(Attack a);
std::optional<Attack> parse_attack(std::string_view name);

struct AttackOptions {
  Attack attack = Attack::kNone;
  unsigned short port = 0;
  std::string token;   // the operator's (audio-operator only: strangers send none)
  std::string avatar;  // the largest file under /avatars/ (bigget)
  // The Host header the attacker sends (with the port added): by default this machine's name,
  // as a stranger's browser on the network would send, so a server that takes a loopback peer
  // asking for a loopback host as its own kiosk's page (the operator) sees a stranger; with
  // "127.0.0.1" the attacker is a local process claiming to be that page.
  std::string host = "127.0.0.1";
  double scale = 1.0;  // multiplies every count and rate (the smoke test's small run)
};

// How each try ended, by kind.
struct Tally {
  std::uint64_t attempts = 0;  // connections (or requests on a kept-alive one) started
  std::uint64_t accepted = 0;  // answered 2xx, or upgraded to a WebSocket
  std::uint64_t held = 0;      // still open at the end without an answer (slowloris, hoarders)
  std::map<int, std::uint64_t> http_status;  // every HTTP status answered, 101 included
  std::map<int, std::uint64_t> ws_close;     // close codes the server sent
  std::uint64_t closed = 0;                  // closed or reset by the server before an answer
  std::uint64_t connect_failed = 0;          // no connection at all (refused, or the backlog full)
  std::uint64_t bytes_sent = 0, bytes_read = 0;
  std::uint64_t samples_sent = 0;  // audio floods

  // Refused: the server said no (an HTTP status >= 400, a close code), closed the
  // connection on it, or never let it connect.
  std::uint64_t refused() const;
  nlohmann::json json() const;
  static Tally from_json(const nlohmann::json& j);
};

// The attacker's process: runs `o.attack` against 127.0.0.1:o.port, writes "ready\n" to
// stdout once its connections are made (at most a few seconds), runs until SIGTERM, then
// writes its Tally as one JSON line and returns.
int run_attacker(const AttackOptions& o);

}  // namespace dancecraft::bench
