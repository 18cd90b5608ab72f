// The NATS link and the edge's frame delivery: subjects, a link that never blocks while NATS
// is absent, a round trip through a real nats-server that is killed and restarted, and an edge
// server that drops malformed frames and passes good ones to its viewers in order. Then NATS on
// an open network (issue 25): credentials that are never printed, a nats-server whose
// per-subject permissions let only the conductor publish frames and only edges announce
// themselves, TLS with checked certificates, and the edge's bounded delivery queue.
#include "dancecraft/server/nats_link.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include "dancecraft/testing/error_of.hpp"

#include <utility>  // before Boost 1.74's asio (it uses std::exchange unincluded)

#include <array>
#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include "dancecraft/core/error.hpp"
#include "dancecraft/server/edge_directory.hpp"
#include "dancecraft/server/pose_frame.hpp"
#include "dancecraft/server/server.hpp"

namespace dancecraft::server {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using namespace std::chrono_literals;

const char* kNatsServer = "/usr/sbin/nats-server";

pid_t start_nats(int port) {
  const pid_t pid = fork();
  if (pid == 0) {
    execl(kNatsServer, kNatsServer, "-a", "127.0.0.1", "-p", std::to_string(port).c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  std::this_thread::sleep_for(400ms);
  return pid;
}
void stop(pid_t pid) {
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
}
template <class F>
bool eventually(F&& f, std::chrono::milliseconds limit = 5000ms) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(20ms);
  }
  return f();
}

std::array<std::byte, kPoseFrameBytes> frame(std::uint32_t sequence) {
  PoseFrame f;
  f.sequence = sequence;
  f.time_s = sequence / 30.0;
  for (auto& q : f.pose.rotations) q = Quat::Identity();
  std::array<std::byte, kPoseFrameBytes> b{};
  encode_pose_frame(f, b);
  return b;
}

// A web root holding an index page, for an edge under test, removed with it.
struct WebRoot {
  std::filesystem::path path;
  explicit WebRoot(const std::string& name)
      : path(std::filesystem::temp_directory_path() / (name + "_" + std::to_string(getpid()))) {
    std::filesystem::create_directories(path);
    std::ofstream(path / "index.html") << "<!doctype html>";
  }
  ~WebRoot() { std::filesystem::remove_all(path); }
  ServerOptions edge_options() const {
    ServerOptions o;
    o.port = 0;
    o.web_root = path;
    return o;
  }
};

TEST(NatsLink, SubjectsNameOneSessionEach) {
  EXPECT_EQ(gathering_subject("party-1"), "dancecraft.gathering.party-1.frames");
  EXPECT_EQ(session_of_subject(gathering_subject("party-1")), "party-1");
  for (const char* s : {"dancecraft.gathering..frames", "dancecraft.gathering.a.b.frames",
                        "other.gathering.a.frames", "dancecraft.gathering.a.audio",
                        "dancecraft.gathering.a b.frames", ""})
    EXPECT_EQ(session_of_subject(s), "") << s;
}

TEST(NatsLink, NeverBlocksAndCountsWhatItDropsWhileNatsIsAbsent) {
  const auto t0 = std::chrono::steady_clock::now();
  NatsLink link("nats://127.0.0.1:9");  // nothing listens there
  for (int i = 0; i < 100; ++i)
    link.publish(gathering_subject("main"), frame(static_cast<std::uint32_t>(i)));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 3s);
  const NatsCounters c = link.counters();
  EXPECT_FALSE(c.connected);
  EXPECT_EQ(c.dropped, 100u);
  EXPECT_EQ(c.published, 0u);
}

TEST(NatsLink, RoundTripSurvivesTheNatsServerDyingAndComingBack) {
  if (!std::filesystem::exists(kNatsServer))
    GTEST_SKIP() << "no nats-server (scripts/setup.sh installs it)";
  const int port = 24000 + static_cast<int>(getpid() % 5000);
  const std::string url = "nats://127.0.0.1:" + std::to_string(port);
  pid_t nats = start_nats(port);
  NatsLink publisher(url), subscriber(url);
  std::mutex m;
  std::vector<std::string> got;
  subscriber.subscribe(std::string(kAllGatherings),
                       [&](std::string_view subject, std::span<const std::byte> data) {
                         std::lock_guard lock(m);
                         got.push_back(std::string(subject) + ":" + std::to_string(data.size()));
                       });
  ASSERT_TRUE(eventually(
      [&] { return publisher.counters().connected && subscriber.counters().connected; }));
  std::this_thread::sleep_for(200ms);  // the subscription reaches the server
  publisher.publish(gathering_subject("a"), frame(1));
  publisher.publish("dancecraft.other", frame(2));  // not matched by the subscription
  ASSERT_TRUE(eventually([&] {
    std::lock_guard lock(m);
    return got.size() == 1;
  }));
  EXPECT_EQ(got[0], gathering_subject("a") + ":416");
  // NATS dies: publishing goes on without blocking (frames dropped, counted), then resumes.
  // Published at a frame clock's pace across the loss: no call may hold its caller (the
  // conductor's frame clock) while libnats handles the lost connection.
  stop(nats);
  std::chrono::steady_clock::duration slowest{};
  for (int i = 0; i < 60; ++i) {
    const auto t = std::chrono::steady_clock::now();
    publisher.publish(gathering_subject("a"), frame(static_cast<std::uint32_t>(100 + i)));
    slowest = std::max(slowest, std::chrono::steady_clock::now() - t);
    std::this_thread::sleep_for(16ms);
  }
  EXPECT_LT(slowest, 20ms);
  ASSERT_TRUE(eventually([&] { return !publisher.counters().connected; }));
  for (int i = 0; i < 10; ++i) publisher.publish(gathering_subject("a"), frame(3));
  EXPECT_GE(publisher.counters().dropped, 10u);
  nats = start_nats(port);
  ASSERT_TRUE(eventually(
      [&] { return publisher.counters().connected && subscriber.counters().connected; }, 10000ms));
  EXPECT_GE(publisher.counters().reconnects, 1u);
  std::this_thread::sleep_for(300ms);
  publisher.publish(gathering_subject("b"), frame(4));
  EXPECT_TRUE(eventually([&] {
    std::lock_guard lock(m);
    return !got.empty() && got.back() == gathering_subject("b") + ":416";
  }));
  stop(nats);
}

TEST(EdgeServer, PassesGoodFramesToItsViewersInOrderAndDropsTheRest) {
  const WebRoot web("dancecraft_edge_test_web");
  ServerOptions o = web.edge_options();
  Server edge(o);
  edge.start();
  asio::io_context ioc;
  websocket::stream<tcp::socket> ws(ioc);
  ws.next_layer().connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), edge.port()));
  ws.handshake("localhost", "/ws?session=party");
  beast::flat_buffer buf;
  ws.read(buf);  // the hello
  ASSERT_TRUE(ws.got_text());
  // An edge takes no audio.
  websocket::stream<tcp::socket> audio(ioc);
  audio.next_layer().connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), edge.port()));
  beast::error_code ec;
  audio.handshake("localhost", "/ws/audio?session=party", ec);
  EXPECT_TRUE(ec);
  std::this_thread::sleep_for(100ms);
  std::array<std::byte, kPoseFrameBytes> bad = frame(7);
  bad[0] = std::byte{'X'};  // wrong magic
  edge.deliver("party", bad);
  edge.deliver("party", std::span<const std::byte>(bad).first(100));  // truncated
  edge.deliver("../etc", frame(8));                                   // not a session name
  edge.deliver("nobody-watches", frame(9));  // fine: kept, nobody to send it to
  // Paced like a conductor (a burst past the viewer's 8-frame queue would lose the oldest).
  for (std::uint32_t s = 10; s < 20; ++s) {
    edge.deliver("party", frame(s));
    std::this_thread::sleep_for(5ms);
  }
  for (std::uint32_t s = 10; s < 20; ++s) {
    buf.clear();
    ws.read(buf);
    const auto d = buf.cdata();
    EXPECT_EQ(
        decode_pose_frame({static_cast<const std::byte*>(d.data()), d.size()}, "edge").sequence, s);
  }
  const ServerCounters c = edge.counters();
  EXPECT_EQ(c.foreign_messages, 3u);
  EXPECT_EQ(c.frames_delivered, 11u);
  ws.close(websocket::close_code::normal);
  edge.stop();
}

// A viewer's socket on `port`, its hello read.
struct TestViewer {
  asio::io_context ioc;
  websocket::stream<tcp::socket> ws{ioc};
  TestViewer(unsigned short port, const std::string& target) {
    ws.next_layer().connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
    ws.handshake("localhost", target);
    beast::flat_buffer buf;
    ws.read(buf);
    EXPECT_TRUE(ws.got_text());
  }
  // The sequence numbers of the next `n` frames.
  std::vector<std::uint32_t> read(std::size_t n) {
    std::vector<std::uint32_t> out;
    for (std::size_t i = 0; i < n; ++i) {
      beast::flat_buffer buf;
      ws.read(buf);
      const auto d = buf.cdata();
      out.push_back(decode_pose_frame({static_cast<const std::byte*>(d.data()), d.size()}, "viewer")
                        .sequence);
    }
    return out;
  }
};

std::vector<std::uint32_t> range(std::uint32_t from, std::uint32_t to) {  // [from, to]
  std::vector<std::uint32_t> v;
  for (std::uint32_t s = from; s <= to; ++s) v.push_back(s);
  return v;
}

TEST(EdgeServer, KeepsRecentFramesForLateJoinersAndForViewersBackFromAnotherEdge) {
  const WebRoot web("dancecraft_edge_recent_test_web");
  ServerOptions o = web.edge_options();
  o.recent_frames = 90;
  o.join_frames = 2;
  Server edge(o);
  edge.start();
  // Frames for a gathering nobody on this edge watches yet: kept all the same.
  for (std::uint32_t s = 0; s < 100; ++s) edge.deliver("party", frame(s));
  std::this_thread::sleep_for(100ms);
  TestViewer joiner(edge.port(), "/ws?session=party");
  EXPECT_EQ(joiner.read(2), range(98, 99));  // at once: two poses to draw between
  // Back from an edge that died after frame 50: everything since, past the 8-frame queue.
  TestViewer back(edge.port(), "/ws?session=party&since=50");
  EXPECT_EQ(back.read(49), range(51, 99));
  // Missed more than is kept: from the oldest kept (the last 90).
  TestViewer far(edge.port(), "/ws?session=party&since=3");
  EXPECT_EQ(far.read(90), range(10, 99));
  // A stream that restarted (a new conductor) while the viewer was away: treated as new.
  TestViewer restarted(edge.port(), "/ws?session=party&since=5000");
  EXPECT_EQ(restarted.read(2), range(98, 99));
  // Up to date already: nothing again, only what comes next. A bad since is ignored.
  TestViewer current(edge.port(), "/ws?session=party&since=99");
  TestViewer junk(edge.port(), "/ws?session=party&since=99999999999");
  edge.deliver("party", frame(100));
  EXPECT_EQ(current.read(1), range(100, 100));
  EXPECT_EQ(junk.read(3), range(98, 100));
  EXPECT_EQ(joiner.read(1), range(100, 100));
  EXPECT_EQ(back.read(1), range(100, 100));
  EXPECT_EQ(edge.counters().frames_replayed, 2u + 49u + 90u + 2u + 0u + 2u);
  edge.stop();
}

TEST(EdgeServer, UnwatchedGatheringsGiveWayToAViewersSession) {
  const WebRoot web("dancecraft_edge_cap_test_web");
  ServerOptions o = web.edge_options();
  o.max_sessions = 2;
  Server edge(o);
  edge.start();
  for (const char* g : {"g1", "g2", "g3", "g4"}) edge.deliver(g, frame(1));
  std::this_thread::sleep_for(100ms);
  ServerCounters c = edge.counters();
  EXPECT_EQ(c.sessions, 3u);       // main and two kept gatherings
  EXPECT_EQ(c.frames_unkept, 2u);  // g3 and g4: no room
  // A viewer of yet another gathering is served, not refused: an unwatched one makes room.
  TestViewer viewer(edge.port(), "/ws?session=mine");
  edge.deliver("mine", frame(2));
  EXPECT_EQ(viewer.read(1), range(2, 2));
  edge.stop();
}

TEST(EdgeServer, ServesItsEdgeDirectoryToAnyOrigin) {
  const WebRoot web("dancecraft_edge_dir_test_web");
  auto directory = std::make_shared<EdgeDirectory>();
  const std::string a = EdgeDirectory::announcement("http://127.0.0.1:9001", 4);
  directory->heard(std::as_bytes(std::span(a.data(), a.size())));
  ServerOptions o = web.edge_options();
  o.edges = directory;
  Server edge(o);
  edge.start();
  asio::io_context ioc;
  beast::tcp_stream s(ioc);
  s.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), edge.port()));
  beast::http::request<beast::http::empty_body> req{beast::http::verb::get, "/api/edges", 11};
  req.set(beast::http::field::host, "localhost");
  beast::http::write(s, req);
  beast::flat_buffer buf;
  beast::http::response<beast::http::string_body> res;
  beast::http::read(s, buf, res);
  EXPECT_EQ(res.result_int(), 200);
  EXPECT_EQ(res[beast::http::field::access_control_allow_origin], "*");
  EXPECT_NE(res.body().find("\"url\":\"http://127.0.0.1:9001\""), std::string::npos) << res.body();
  edge.stop();
}

// ---- NATS on an open network (issue 25) ----

TEST(NatsSecurity, RedactsEveryPasswordAndToken) {
  EXPECT_EQ(redact_nats_url("nats://127.0.0.1:4222"), "nats://127.0.0.1:4222");
  EXPECT_EQ(redact_nats_url("nats://edge:s3cret@nats.example:4222"),
            "nats://edge:***@nats.example:4222");
  EXPECT_EQ(redact_nats_url("tls://t0ken@nats.example"), "tls://***@nats.example");
  EXPECT_EQ(redact_nats_url("nats://edge:p@ss:w@host:4222/x"),
            "nats://edge:***@host:4222/x");                               // '@' in it
  EXPECT_EQ(redact_nats_url("edge:pw@host:4222"), "edge:***@host:4222");  // no scheme
  EXPECT_EQ(redact_nats_url("nats://a:pw1@h1:1,nats://h2:2,nats://tok@h3:3"),
            "nats://a:***@h1:1,nats://h2:2,nats://***@h3:3");
  EXPECT_EQ(redact_nats_url("nats://host/path@x"),
            "nats://host/path@x");  // an '@' past the authority
}

// A file in a folder of the test's own, removed with it.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& name)
      : path(std::filesystem::temp_directory_path() / (name + "_" + std::to_string(getpid()))) {
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path / name) << text;
    return (path / name).string();
  }
};

using testing_support::error_of;

// nats.io's documented example user NKey (nkey_auth.md): a public test pair, no secret.
constexpr const char* kNKeySeed = "SUACSSL3UAHUDXKFSNVUZRF5UHPMWZ6BFDTJ7M6USDXIEDNPPQYYYCU3VY";
constexpr const char* kNKeyPublic = "UDXU4RCSJNZOIQHZNWXHXORDPRTGNJAHAHFRGZNEEJCPQTT2M7NLCNF4";

TEST(NatsSecurity, BadCredentialOptionsAreRefusedNamingTheOptionNotTheSecret) {
  const TempDir dir("dancecraft_nats_options_test");
  NatsOptions two;
  two.url = "nats://127.0.0.1:9";
  two.user = "edge";
  two.password = "pw-7a1c";
  two.token = "tok-39fd";
  std::string e = error_of([&] { NatsLink link(two); });
  EXPECT_NE(e.find("more than one source"), std::string::npos) << e;
  EXPECT_NE(e.find("--nats-user"), std::string::npos) << e;
  EXPECT_EQ(e.find("pw-7a1c"), std::string::npos) << e;
  EXPECT_EQ(e.find("tok-39fd"), std::string::npos) << e;
  NatsOptions in_url;
  in_url.url = "nats://edge:pw-7a1c@127.0.0.1:9";
  in_url.token = "tok-39fd";
  e = error_of([&] { NatsLink link(in_url); });
  EXPECT_NE(e.find("nats://edge:***@127.0.0.1:9"), std::string::npos) << e;
  EXPECT_EQ(e.find("pw-7a1c"), std::string::npos) << e;
  NatsOptions password_alone;
  password_alone.url = "nats://127.0.0.1:9";
  password_alone.password = "pw-7a1c";
  e = error_of([&] { NatsLink link(password_alone); });
  EXPECT_NE(e.find("--nats-user"), std::string::npos) << e;
  EXPECT_EQ(e.find("pw-7a1c"), std::string::npos) << e;
  // An NKey file with a seed but no public key: named, its seed never repeated.
  NatsOptions nkey;
  nkey.url = "nats://127.0.0.1:9";
  nkey.nkey_file = dir.write("seed-only.nk", std::string(kNKeySeed) + "\n");
  e = error_of([&] { NatsLink link(nkey); });
  EXPECT_NE(e.find("seed-only.nk"), std::string::npos) << e;
  EXPECT_NE(e.find("public key"), std::string::npos) << e;
  EXPECT_EQ(e.find(kNKeySeed), std::string::npos) << e;
  nkey.nkey_file = (dir.path / "absent.nk").string();
  EXPECT_NE(error_of([&] { NatsLink link(nkey); }).find("absent.nk"), std::string::npos);
  NatsOptions creds;
  creds.url = "nats://127.0.0.1:9";
  creds.creds_file = (dir.path / "absent.creds").string();
  EXPECT_NE(error_of([&] { NatsLink link(creds); }).find("absent.creds"), std::string::npos);
  NatsOptions half_tls;
  half_tls.url = "nats://127.0.0.1:9";
  half_tls.cert_file = dir.write("client.pem", "x");
  e = error_of([&] { NatsLink link(half_tls); });
  EXPECT_NE(e.find("--nats-key"), std::string::npos) << e;
  NatsOptions bad_ca;
  bad_ca.url = "nats://127.0.0.1:9";
  bad_ca.ca_file = dir.write("ca.pem", "not a certificate");
  e = error_of([&] { NatsLink link(bad_ca); });
  EXPECT_NE(e.find("ca.pem"), std::string::npos) << e;
}

// A free TCP port on loopback (bound, read, released).
int free_port() {
  asio::io_context ioc;
  tcp::acceptor a(ioc, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
  return a.local_endpoint().port();
}

// nats-server with a configuration the test writes, on a free loopback port; killed with it.
struct ConfiguredNats {
  int port = free_port();
  pid_t pid = -1;
  ConfiguredNats(const TempDir& dir, const std::string& body) {
    const std::string conf =
        dir.write("nats.conf", "listen: 127.0.0.1:" + std::to_string(port) + "\n" + body);
    pid = fork();
    if (pid == 0) {
      const int null = ::open("/dev/null", O_WRONLY);
      dup2(null, 1);
      dup2(null, 2);
      execl(kNatsServer, kNatsServer, "-c", conf.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    // Ready once it accepts.
    eventually([&] {
      asio::io_context ioc;
      tcp::socket s(ioc);
      beast::error_code ec;
      s.connect(
          tcp::endpoint(asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)),
          ec);
      return !ec;
    });
  }
  ~ConfiguredNats() { stop(pid); }
  std::string url(const std::string& scheme = "nats") const {
    return scheme + "://127.0.0.1:" + std::to_string(port);
  }
};

NatsOptions as_user(const std::string& url, const std::string& user, const std::string& password) {
  NatsOptions o;
  o.url = url;
  o.user = user;
  o.password = password;
  return o;
}

// What one subscription heard, thread-safe.
struct Heard {
  std::mutex m;
  std::vector<std::string> messages;  // "subject payload"
  NatsLink::Handler handler() {
    return [this](std::string_view subject, std::span<const std::byte> data) {
      std::lock_guard lock(m);
      messages.push_back(std::string(subject) + " " +
                         std::string(reinterpret_cast<const char*>(data.data()), data.size()));
    };
  }
  bool has(const std::string& s) {
    std::lock_guard lock(m);
    return std::find(messages.begin(), messages.end(), s) != messages.end();
  }
  std::vector<std::string> all() {
    std::lock_guard lock(m);
    return messages;
  }
};

std::span<const std::byte> bytes(const std::string& s) {
  return std::as_bytes(std::span(s.data(), s.size()));
}

// The permissions a gathering on an open network runs with (docs/gathering.md, "NATS security").
const char* kGatheringAuthorization = R"(
authorization {
  users = [
    { user: conductor, password: "conductor-pw-5e1b",
      permissions: { publish: ["dancecraft.gathering.*.frames"], subscribe: ["dancecraft.edges"] } }
    { user: edge, password: "edge-pw-c07d",
      permissions: { publish: ["dancecraft.edges"], subscribe: ["dancecraft.gathering.*.frames", "dancecraft.edges"] } }
    { nkey: UDXU4RCSJNZOIQHZNWXHXORDPRTGNJAHAHFRGZNEEJCPQTT2M7NLCNF4,
      permissions: { publish: ["dancecraft.edges"], subscribe: ["dancecraft.gathering.*.frames", "dancecraft.edges"] } }
    { user: stranger, password: "stranger-pw-99aa",
      permissions: { publish: ["stranger.chat"], subscribe: [">"] } }
  ]
}
)";

TEST(NatsSecurity, OnlyTheConductorPublishesFramesAndOnlyEdgesAnnounceThemselves) {
  if (!std::filesystem::exists(kNatsServer))
    GTEST_SKIP() << "no nats-server (scripts/setup.sh installs it)";
  const TempDir dir("dancecraft_nats_permissions_test");
  const ConfiguredNats nats(dir, kGatheringAuthorization);
  testing::internal::CaptureStderr();
  {
    NatsLink conductor(as_user(nats.url(), "conductor", "conductor-pw-5e1b"));
    // The edge's password in its URL: accepted, and printed redacted.
    NatsLink edge("nats://edge:edge-pw-c07d@127.0.0.1:" + std::to_string(nats.port));
    NatsOptions by_nkey;
    by_nkey.url = nats.url();
    by_nkey.nkey_file =
        dir.write("edge.nk", std::string(kNKeyPublic) + "\n" + kNKeySeed + "\n");  // any order
    NatsLink nkey_edge(by_nkey);
    NatsLink stranger(as_user(nats.url(), "stranger", "stranger-pw-99aa"));
    Heard edge_frames, conductor_edges, stranger_frames, stranger_chat;
    edge.subscribe(std::string(kAllGatherings), edge_frames.handler());
    conductor.subscribe(std::string(kEdgeSubject), conductor_edges.handler());
    stranger.subscribe(std::string(kAllGatherings), stranger_frames.handler());  // may listen
    stranger.subscribe("stranger.chat", stranger_chat.handler());
    ASSERT_TRUE(eventually([&] {
      return conductor.counters().connected && edge.counters().connected &&
             nkey_edge.counters().connected && stranger.counters().connected;
    }));
    std::this_thread::sleep_for(200ms);  // the subscriptions reach the server
    const std::string party = gathering_subject("party");
    conductor.publish(party, bytes("frame-1"));
    EXPECT_TRUE(eventually([&] { return edge_frames.has(party + " frame-1"); }));
    EXPECT_TRUE(eventually([&] { return stranger_frames.has(party + " frame-1"); }));
    // The stranger injects a frame and announces an edge of its own: both refused.
    stranger.publish(party, bytes("forged-frame"));
    stranger.publish(std::string(kEdgeSubject),
                     bytes(EdgeDirectory::announcement("http://evil.example:80", 0)));
    stranger.publish("stranger.chat", bytes("hello"));  // what it may do still works
    EXPECT_TRUE(eventually([&] { return stranger.counters().refused == 2; }));
    EXPECT_TRUE(eventually([&] { return stranger_chat.has("stranger.chat hello"); }));
    EXPECT_TRUE(stranger.counters().connected);  // refused, not thrown out
    // An edge may announce itself but not publish frames, the NKey edge alike.
    edge.publish(party, bytes("edge-frame"));
    nkey_edge.publish(party, bytes("nkey-edge-frame"));
    nkey_edge.publish(std::string(kEdgeSubject), bytes("nkey-edge-here"));
    edge.publish(std::string(kEdgeSubject), bytes("edge-here"));
    EXPECT_TRUE(eventually(
        [&] { return edge.counters().refused == 1 && nkey_edge.counters().refused == 1; }));
    EXPECT_TRUE(eventually([&] { return conductor_edges.has("dancecraft.edges edge-here"); }));
    EXPECT_TRUE(eventually([&] { return conductor_edges.has("dancecraft.edges nkey-edge-here"); }));
    // The server refused each of those before it heard the next frame of the conductor's:
    // once that frame is in, a forged message that was passed on would be in as well.
    conductor.publish(party, bytes("frame-2"));
    ASSERT_TRUE(eventually([&] { return edge_frames.has(party + " frame-2"); }));
    EXPECT_EQ(edge_frames.all(),
              (std::vector<std::string>{party + " frame-1", party + " frame-2"}));
    const std::vector<std::string> announced =
        conductor_edges.all();  // two publishers: either order
    EXPECT_EQ(
        std::set<std::string>(announced.begin(), announced.end()),
        (std::set<std::string>{"dancecraft.edges nkey-edge-here", "dancecraft.edges edge-here"}));
    EXPECT_EQ(announced.size(), 2u);
    EXPECT_EQ(conductor.counters().refused, 0u);
    EXPECT_TRUE(edge.counters().connected && nkey_edge.counters().connected);
  }
  const std::string log = testing::internal::GetCapturedStderr();
  for (const char* secret : {"conductor-pw-5e1b", "edge-pw-c07d", "stranger-pw-99aa", kNKeySeed})
    EXPECT_EQ(log.find(secret), std::string::npos) << secret << " in:\n" << log;
  EXPECT_NE(log.find("nats://edge:***@127.0.0.1"), std::string::npos) << log;
  EXPECT_NE(log.find("Permissions Violation for Publish to \"dancecraft."), std::string::npos)
      << log;
}

TEST(NatsSecurity, AWrongPasswordIsRefusedAtConnectAndNeverPrinted) {
  if (!std::filesystem::exists(kNatsServer))
    GTEST_SKIP() << "no nats-server (scripts/setup.sh installs it)";
  const TempDir dir("dancecraft_nats_wrong_password_test");
  const ConfiguredNats nats(dir, kGatheringAuthorization);
  testing::internal::CaptureStderr();
  {
    NatsLink wrong(as_user(nats.url(), "conductor", "not-the-pw-1d2e"));
    NatsLink wrong_in_url("nats://conductor:not-the-pw-3f4a@127.0.0.1:" +
                          std::to_string(nats.port));
    NatsLink anonymous(nats.url());
    for (NatsLink* l : {&wrong, &wrong_in_url, &anonymous})
      EXPECT_TRUE(eventually([&] { return l->counters().state == NatsState::refused; }))
          << to_string(l->counters().state);
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < 10; ++i)
      wrong.publish(gathering_subject("party"), frame(static_cast<std::uint32_t>(i)));
    EXPECT_LT(std::chrono::steady_clock::now() - t0, 100ms);
    EXPECT_EQ(wrong.counters().dropped, 10u);
    EXPECT_EQ(wrong.counters().published, 0u);
    // An edge subscribing on a refused link is not thrown out: it has said why already.
    EXPECT_NO_THROW(wrong.subscribe(std::string(kAllGatherings),
                                    [](std::string_view, std::span<const std::byte>) {}));
  }
  const std::string log = testing::internal::GetCapturedStderr();
  EXPECT_EQ(log.find("not-the-pw-1d2e"), std::string::npos) << log;
  EXPECT_EQ(log.find("not-the-pw-3f4a"), std::string::npos) << log;
  EXPECT_NE(log.find("nats://conductor:***@127.0.0.1"), std::string::npos) << log;
  EXPECT_NE(log.find("refused (by the server's authorization"), std::string::npos) << log;
}

TEST(NatsSecurity, ATokenFromTheOptionsOrInTheUrl) {
  if (!std::filesystem::exists(kNatsServer))
    GTEST_SKIP() << "no nats-server (scripts/setup.sh installs it)";
  const TempDir dir("dancecraft_nats_token_test");
  const ConfiguredNats nats(dir, "authorization { token: \"tok-8b6c\" }\n");
  NatsOptions by_option;
  by_option.url = nats.url();
  by_option.token = "tok-8b6c";
  NatsLink a(by_option), b("nats://tok-8b6c@127.0.0.1:" + std::to_string(nats.port));
  NatsOptions wrong = by_option;
  wrong.token = "tok-0000";
  NatsLink c(wrong);
  EXPECT_TRUE(eventually([&] { return a.counters().connected && b.counters().connected; }));
  EXPECT_TRUE(eventually([&] { return c.counters().state == NatsState::refused; }));
  Heard heard;
  b.subscribe("dancecraft.edges", heard.handler());
  std::this_thread::sleep_for(200ms);
  a.publish("dancecraft.edges", bytes("hi"));
  EXPECT_TRUE(eventually([&] { return heard.has("dancecraft.edges hi"); }));
}

// Handlers held until the test opens it; opened at the latest as the test ends, so that a
// failed check never leaves libnats' delivery thread waiting.
struct Gate {
  std::mutex m;
  std::condition_variable cv;
  bool is_open = false;
  void wait() {
    std::unique_lock lock(m);
    cv.wait(lock, [&] { return is_open; });
  }
  void open() {
    {
      std::lock_guard lock(m);
      is_open = true;
    }
    cv.notify_all();
  }
};
struct OpensAtExit {
  Gate& gate;
  ~OpensAtExit() { gate.open(); }
};

TEST(NatsSecurity, TheDeliveryQueueIsBoundedAndWhatItDropsIsCounted) {
  if (!std::filesystem::exists(kNatsServer))
    GTEST_SKIP() << "no nats-server (scripts/setup.sh installs it)";
  const TempDir dir("dancecraft_nats_queue_test");
  const ConfiguredNats nats(dir, "");
  Gate gate;
  std::atomic<int> handled{0}, handled_by_bytes{0};
  NatsLink publisher(nats.url()), edge(nats.url());
  const OpensAtExit opens{gate};
  // Handlers stuck on their first message while 300 more arrive each: one queue bounded by
  // messages (20), one by bytes (10 frames' worth).
  edge.subscribe(
      gathering_subject("a"),
      [&](std::string_view, std::span<const std::byte>) {
        gate.wait();
        ++handled;
      },
      /*pending_messages=*/20);
  edge.subscribe(
      gathering_subject("b"),
      [&](std::string_view, std::span<const std::byte>) {
        gate.wait();
        ++handled_by_bytes;
      },
      /*pending_messages=*/1000, /*pending_bytes=*/10 * static_cast<int>(kPoseFrameBytes));
  ASSERT_TRUE(
      eventually([&] { return publisher.counters().connected && edge.counters().connected; }));
  std::this_thread::sleep_for(200ms);
  for (std::uint32_t s = 0; s < 300; ++s) {
    publisher.publish(gathering_subject("a"), frame(s));
    publisher.publish(gathering_subject("b"), frame(s));
  }
  // All but the one in each handler and the bound behind it are dropped, and counted.
  constexpr std::uint64_t kKept = (1 + 20) + (1 + 10);
  EXPECT_TRUE(eventually([&] { return edge.counters().queue_dropped >= 600 - kKept; }))
      << edge.counters().queue_dropped;
  gate.open();
  ASSERT_TRUE(eventually([&] {
    return handled + handled_by_bytes + edge.counters().queue_dropped == 600;
  })) << handled
      << " + " << handled_by_bytes << " + " << edge.counters().queue_dropped;
  EXPECT_GE(handled.load(), 2);
  EXPECT_LE(handled.load(), 1 + 20);
  EXPECT_GE(handled_by_bytes.load(), 2);
  EXPECT_LE(handled_by_bytes.load(), 1 + 10);
  EXPECT_EQ(edge.counters().received, static_cast<std::uint64_t>(handled + handled_by_bytes));
  // The subscription goes on once its handler keeps up.
  const int before = handled;
  publisher.publish(gathering_subject("a"), frame(1000));
  EXPECT_TRUE(eventually([&] { return handled == before + 1; }));
  EXPECT_TRUE(edge.counters().connected);
}

// A CA, a server certificate for 127.0.0.1 and a client certificate, made with the openssl CLI.
struct TestCertificates {
  const TempDir& dir;
  explicit TestCertificates(const TempDir& d) : dir(d) {
    const std::string p = dir.path.string() + "/";
    const std::string ec = " -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes ";
    const std::string cmd =
        "cd '" + p + "' && (openssl req -x509" + ec +
        "-keyout ca.key -out ca.pem -days 2 -subj '/CN=dancecraft test CA'" + " && openssl req" +
        ec + "-keyout server.key -out server.csr -subj '/CN=127.0.0.1'" +
        " && printf 'subjectAltName=IP:127.0.0.1\\n' > server.ext" +
        " && openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out "
        "server.pem -days 2 -extfile server.ext" +
        " && openssl req" + ec + "-keyout client.key -out client.csr -subj '/CN=edge'" +
        " && openssl x509 -req -in client.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out "
        "client.pem -days 2" +
        " && openssl req -x509" + ec +
        "-keyout rogue.key -out rogue.pem -days 2 -subj '/CN=127.0.0.1'" + ") > openssl.log 2>&1";
    ok = std::system(cmd.c_str()) == 0;
  }
  bool ok = false;
  std::string operator()(const std::string& name) const { return (dir.path / name).string(); }
};

TEST(NatsSecurity, TlsChecksTheServersCertificateAndShowsItsOwn) {
  if (!std::filesystem::exists(kNatsServer))
    GTEST_SKIP() << "no nats-server (scripts/setup.sh installs it)";
  const TempDir dir("dancecraft_nats_tls_test");
  const TestCertificates cert(dir);
  ASSERT_TRUE(cert.ok) << "openssl (scripts/setup.sh installs it) failed; see "
                       << cert("openssl.log");
  const ConfiguredNats nats(dir, "tls { cert_file: \"" + cert("server.pem") + "\", key_file: \"" +
                                     cert("server.key") + "\", ca_file: \"" + cert("ca.pem") +
                                     "\", verify: true, timeout: 2 }\n");
  NatsOptions good;
  good.url = nats.url();
  good.ca_file = cert("ca.pem");
  good.cert_file = cert("client.pem");
  good.key_file = cert("client.key");
  NatsOptions by_scheme = good;
  by_scheme.url = nats.url("tls");
  NatsLink a(good), b(by_scheme);
  ASSERT_TRUE(eventually([&] { return a.counters().connected && b.counters().connected; }));
  Heard heard;
  b.subscribe(std::string(kAllGatherings), heard.handler());
  std::this_thread::sleep_for(200ms);
  a.publish(gathering_subject("party"), bytes("over-tls"));
  EXPECT_TRUE(eventually([&] { return heard.has(gathering_subject("party") + " over-tls"); }));
  // No client certificate; a CA that did not sign the server's (the system's, then a rogue
  // one); no TLS at all: none of them gets in.
  NatsOptions no_client_cert = good;
  no_client_cert.cert_file = no_client_cert.key_file = "";
  NatsOptions system_ca = good;
  system_ca.ca_file = "";
  NatsOptions rogue_ca = good;
  rogue_ca.ca_file = cert("rogue.pem");
  NatsLink c(no_client_cert), d(system_ca), e(rogue_ca), f(nats.url());
  for (NatsLink* l : {&c, &d, &e, &f})
    EXPECT_TRUE(eventually([&] { return l->counters().state == NatsState::refused; }))
        << to_string(l->counters().state);
}

TEST(NatsSecurity, RequiringTlsRefusesAServerWithout) {
  if (!std::filesystem::exists(kNatsServer))
    GTEST_SKIP() << "no nats-server (scripts/setup.sh installs it)";
  const TempDir dir("dancecraft_nats_require_tls_test");
  const ConfiguredNats nats(dir, "");
  NatsOptions o;
  o.url = nats.url();
  o.tls = true;
  NatsLink required(o), plain(nats.url());
  ASSERT_TRUE(eventually([&] { return plain.counters().connected; }));
  EXPECT_TRUE(eventually([&] { return required.counters().state == NatsState::refused; }));
  required.publish(gathering_subject("party"), frame(1));
  EXPECT_EQ(required.counters().published, 0u);
}

}  // namespace
}  // namespace dancecraft::server
