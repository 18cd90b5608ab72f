// The NATS link and the edge's frame delivery: subjects, a link that never blocks while NATS
// is absent, a round trip through a real nats-server that is killed and restarted, and an edge
// server that drops malformed frames and passes good ones to its viewers in order.
#include "dancecraft/server/nats_link.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <utility>  // before Boost 1.74's asio (it uses std::exchange unincluded)

#include <array>
#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>
#include <vector>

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
    execl(kNatsServer, kNatsServer, "-a", "127.0.0.1", "-p", std::to_string(port).c_str(), static_cast<char*>(nullptr));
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
  for (const char* s : {"dancecraft.gathering..frames", "dancecraft.gathering.a.b.frames", "other.gathering.a.frames",
                        "dancecraft.gathering.a.audio", "dancecraft.gathering.a b.frames", ""})
    EXPECT_EQ(session_of_subject(s), "") << s;
}

TEST(NatsLink, NeverBlocksAndCountsWhatItDropsWhileNatsIsAbsent) {
  const auto t0 = std::chrono::steady_clock::now();
  NatsLink link("nats://127.0.0.1:9");  // nothing listens there
  for (int i = 0; i < 100; ++i) link.publish(gathering_subject("main"), frame(static_cast<std::uint32_t>(i)));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 3s);
  const NatsCounters c = link.counters();
  EXPECT_FALSE(c.connected);
  EXPECT_EQ(c.dropped, 100u);
  EXPECT_EQ(c.published, 0u);
}

TEST(NatsLink, RoundTripSurvivesTheNatsServerDyingAndComingBack) {
  if (!std::filesystem::exists(kNatsServer)) GTEST_SKIP() << "no nats-server (scripts/setup.sh installs it)";
  const int port = 24000 + static_cast<int>(getpid() % 5000);
  const std::string url = "nats://127.0.0.1:" + std::to_string(port);
  pid_t nats = start_nats(port);
  NatsLink publisher(url), subscriber(url);
  std::mutex m;
  std::vector<std::string> got;
  subscriber.subscribe(std::string(kAllGatherings), [&](std::string_view subject, std::span<const std::byte> data) {
    std::lock_guard lock(m);
    got.push_back(std::string(subject) + ":" + std::to_string(data.size()));
  });
  ASSERT_TRUE(eventually([&] { return publisher.counters().connected && subscriber.counters().connected; }));
  std::this_thread::sleep_for(200ms);  // the subscription reaches the server
  publisher.publish(gathering_subject("a"), frame(1));
  publisher.publish("dancecraft.other", frame(2));  // not matched by the subscription
  ASSERT_TRUE(eventually([&] { std::lock_guard lock(m); return got.size() == 1; }));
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
  ASSERT_TRUE(eventually([&] { return publisher.counters().connected && subscriber.counters().connected; }, 10000ms));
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
  edge.deliver("../etc", frame(8));                                    // not a session name
  edge.deliver("nobody-watches", frame(9));                            // fine: kept, nobody to send it to
  // Paced like a conductor (a burst past the viewer's 8-frame queue would lose the oldest).
  for (std::uint32_t s = 10; s < 20; ++s) {
    edge.deliver("party", frame(s));
    std::this_thread::sleep_for(5ms);
  }
  for (std::uint32_t s = 10; s < 20; ++s) {
    buf.clear();
    ws.read(buf);
    const auto d = buf.cdata();
    EXPECT_EQ(decode_pose_frame({static_cast<const std::byte*>(d.data()), d.size()}, "edge").sequence, s);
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
      out.push_back(decode_pose_frame({static_cast<const std::byte*>(d.data()), d.size()}, "viewer").sequence);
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
  EXPECT_EQ(c.sessions, 3u);  // main and two kept gatherings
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

}  // namespace
}  // namespace dancecraft::server
