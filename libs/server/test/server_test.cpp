// The server end to end on loopback: pages, the status API, avatars, the viewer socket's
// frames, audio in over a socket making the dancer dance, and hostile input.
#include <gtest/gtest.h>

#include "server_world.hpp"

namespace dancecraft::server {
namespace {

using namespace test;

TEST(Server, ServesThePageTheStatusAndTheAvatars) {
  World w;
  const Reply page = get(w.port(), "/");
  EXPECT_EQ(page.status, 200u);
  EXPECT_NE(page.body.find("DanceCraft"), std::string::npos);
  EXPECT_EQ(get(w.port(), "/missing.js").status, 404u);
  EXPECT_EQ(get(w.port(), "/../../etc/passwd").status, 404u);
  EXPECT_EQ(get(w.port(), "/", http::verb::post).status, 405u);
  const Reply s = get(w.port(), "/api/status");
  EXPECT_EQ(s.type, "application/json");
  const auto j = nlohmann::json::parse(s.body);
  EXPECT_EQ(j.at("activity"), "idle");  // no audio yet
  EXPECT_EQ(j.at("music").at("type"), "none");
  const auto avatars = nlohmann::json::parse(get(w.port(), "/api/avatars").body);
  ASSERT_GE(avatars.size(), 10u);
  const Reply glb = get(w.port(), avatars[0].at("url").get<std::string>());
  EXPECT_EQ(glb.status, 200u);
  EXPECT_EQ(glb.body.substr(0, 4), "glTF");
  EXPECT_EQ(get(w.port(), "/avatars/README.md").status, 404u);
}

TEST(Server, ExportsTheDanceSoFarAsBvhThatReimports) {
  World w;
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  const Reply r = get(w.port(), "/api/export.bvh");
  ASSERT_EQ(r.status, 200u);
  const motion::BvhClip clip = motion::parse_bvh(r.body, "export.bvh");
  EXPECT_GE(clip.motion.num_frames, 15);
  EXPECT_EQ(clip.motion.num_joints, 22);
  EXPECT_NEAR(clip.motion.fps, 30.0f, 1e-3f);
  const auto frames = status(w.port()).at("frames").get<int>();
  EXPECT_LE(clip.motion.num_frames, frames);
}

TEST(Server, AViewerGetsAHelloThenThirtyFramesASecondInOrder) {
  World w;
  asio::io_context ioc;
  websocket::stream<tcp::socket> ws(ioc);
  ws.next_layer().connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), w.port()));
  ws.handshake("localhost", "/ws");
  beast::flat_buffer buf;
  ws.read(buf);
  ASSERT_TRUE(ws.got_text());
  const auto hello = nlohmann::json::parse(beast::buffers_to_string(buf.data()));
  EXPECT_EQ(hello.at("frame_bytes"), kPoseFrameBytes);
  EXPECT_EQ(hello.at("fps"), 30.0);
  ASSERT_EQ(hello.at("joints").size(), 22u);
  EXPECT_EQ(hello.at("joints")[0], "hips");
  EXPECT_EQ(hello.at("joints")[21], "rightToes");
  EXPECT_EQ(hello.at("face")[5], "blink");
  EXPECT_NEAR(hello.at("hips_height").get<double>(), 0.95, 1e-6);
  buf.clear();
  std::vector<PoseFrame> frames;
  const auto t0 = std::chrono::steady_clock::now();
  while (frames.size() < 31) {
    ws.read(buf);
    ASSERT_TRUE(ws.got_binary());
    const auto d = buf.cdata();
    frames.push_back(decode_pose_frame({static_cast<const std::byte*>(d.data()), d.size()}, "ws"));
    buf.clear();
  }
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GT(elapsed, 0.8);  // 30 intervals at 30 fps
  EXPECT_LT(elapsed, 2.0);
  for (std::size_t i = 1; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].sequence, frames[i - 1].sequence + 1);
    EXPECT_NEAR(frames[i].time_s - frames[i - 1].time_s, 1.0 / 30.0, 1e-9);
    EXPECT_NEAR(frames[i].pose.rotations[0].norm(), 1.0f, 1e-4f);
  }
  EXPECT_GE(status(w.port()).at("viewers"), 1);
  ws.close(websocket::close_code::normal);
}

TEST(Server, MusicOverTheAudioSocketMakesItDance) {
  World w;
  const audio::AudioBuffer song =
      audio::decode_file(kData / "audio-examples" / "electronic_nekodex_welcome_to_osu.ogg");
  ASSERT_EQ(song.channels, 2);
  asio::io_context ioc;
  websocket::stream<tcp::socket> ws(ioc);
  ws.next_layer().connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), w.port()));
  ws.handshake("localhost", "/ws/audio");
  ws.text(true);
  ws.write(asio::buffer(
      nlohmann::json{{"rate", song.sample_rate}, {"channels", 2}, {"format", "s16"}}.dump()));
  ws.binary(true);
  // 12 s of the song from 20 s in, as 16-bit stereo in 50 ms blocks, four times real time.
  const std::size_t block = static_cast<std::size_t>(song.sample_rate / 20);
  std::vector<std::int16_t> pcm(block * 2);
  bool danced = false;
  std::string type;
  // At least 6 s of it: the dancer reacts within a second, the tempo needs a full window.
  for (std::size_t b = 0; b < 240 && !(danced && b >= 120); ++b) {
    const std::size_t first = static_cast<std::size_t>(20 * song.sample_rate) + b * block;
    for (std::size_t i = 0; i < block * 2; ++i)
      pcm[i] = static_cast<std::int16_t>(std::clamp(song.samples[first * 2 + i], -1.0f, 1.0f) *
                                         32767.0f);
    ws.write(asio::buffer(pcm.data(), pcm.size() * 2));
    std::this_thread::sleep_for(std::chrono::microseconds(12500));
    if (b % 10 == 9) {
      const auto s = status(w.port());
      type = s.at("music").at("type").get<std::string>();
      danced = danced || s.at("activity") != "idle";
    }
  }
  EXPECT_TRUE(danced) << "music type " << type;
  EXPECT_NE(type, "none");
  const auto s = status(w.port());
  EXPECT_EQ(s.at("audio").at("rate"), song.sample_rate);
  EXPECT_GT(s.at("music").at("tempo_bpm").get<double>(), 0.0);
  EXPECT_EQ(s.at("audio").at("samples_dropped"), 0);
  ws.close(websocket::close_code::normal);
}

// Streams `seconds` of a song from `from_s` as 16-bit stereo into session `name`, four times
// real time, in 50 ms blocks; returns the socket, still open.
std::unique_ptr<websocket::stream<tcp::socket>> feed(asio::io_context& ioc, unsigned short port,
                                                     const std::string& name,
                                                     const audio::AudioBuffer& song, double from_s,
                                                     double seconds) {
  auto ws = std::make_unique<websocket::stream<tcp::socket>>(ioc);
  ws->next_layer().connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  ws->handshake("localhost", "/ws/audio?session=" + name);
  ws->text(true);
  ws->write(asio::buffer(nlohmann::json{
      {"rate", song.sample_rate},
      {"channels", song.channels},
      {"format", "s16"}}.dump()));
  ws->binary(true);
  const auto block = static_cast<std::size_t>(song.sample_rate / 20);
  const auto ch = static_cast<std::size_t>(song.channels);
  std::vector<std::int16_t> pcm(block * ch);
  for (std::size_t b = 0; b < static_cast<std::size_t>(seconds * 20); ++b) {
    const std::size_t first = static_cast<std::size_t>(from_s * song.sample_rate) + b * block;
    for (std::size_t i = 0; i < block * ch; ++i)
      pcm[i] = static_cast<std::int16_t>(std::clamp(song.samples[first * ch + i], -1.0f, 1.0f) *
                                         32767.0f);
    ws->write(asio::buffer(pcm.data(), pcm.size() * 2));
    std::this_thread::sleep_for(std::chrono::microseconds(12500));
  }
  return ws;
}

TEST(Server, EachKioskSessionDancesToItsOwnAudio) {
  World w(44100, {}, true);
  const audio::AudioBuffer song =
      audio::decode_file(kData / "audio-examples" / "electronic_nekodex_welcome_to_osu.ogg");
  // Session b exists (a viewer watches it) but hears nothing; session a gets 8 s of music.
  asio::io_context ioc;
  websocket::stream<tcp::socket> viewer(ioc);
  viewer.next_layer().connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), w.port()));
  viewer.handshake("localhost", "/ws?session=b");
  beast::flat_buffer buf;
  viewer.read(buf);
  EXPECT_EQ(nlohmann::json::parse(beast::buffers_to_string(buf.data())).at("session"), "b");
  auto a = feed(ioc, w.port(), "a", song, 20, 8);
  const auto sa = nlohmann::json::parse(get(w.port(), "/api/status?session=a").body);
  const auto sb = nlohmann::json::parse(get(w.port(), "/api/status?session=b").body);
  const auto sm = status(w.port());
  EXPECT_EQ(sa.at("session"), "a");
  EXPECT_NE(sa.at("activity"), "idle");
  EXPECT_NE(sa.at("music").at("type"), "none");
  EXPECT_EQ(sa.at("audio").at("sources"), 1);
  EXPECT_EQ(sb.at("activity"), "idle");
  EXPECT_EQ(sb.at("audio").at("samples_in"), 0);
  EXPECT_EQ(sb.at("viewers"), 1);
  EXPECT_EQ(sm.at("session"), "main");
  EXPECT_EQ(sm.at("audio").at("samples_in"), 0);  // main heard none of it
  EXPECT_EQ(sm.at("sessions"), 3);
  const auto list = nlohmann::json::parse(get(w.port(), "/api/sessions").body).at("sessions");
  std::set<std::string> names;
  for (const auto& s : list) names.insert(s.at("name").get<std::string>());
  EXPECT_EQ(names, (std::set<std::string>{"a", "b", "main"}));
  // The viewer of b gets b's frames, in order.
  std::uint32_t last = 0;
  for (int i = 0; i < 10; ++i) {
    buf.clear();
    viewer.read(buf);
    const auto d = buf.cdata();
    const PoseFrame f =
        decode_pose_frame({static_cast<const std::byte*>(d.data()), d.size()}, "ws");
    if (i > 0) {
      EXPECT_EQ(f.sequence, last + 1);
    }
    last = f.sequence;
  }
  // Each session exports its own dance.
  EXPECT_EQ(get(w.port(), "/api/export.bvh?session=a").status, 200u);
  a->close(websocket::close_code::normal);
  viewer.close(websocket::close_code::normal);
}

TEST(Server, RefusesBadUnknownAndTooManySessionsAndClosesIdleOnes) {
  {
    World only_main;  // no factory: main only
    EXPECT_EQ(get(only_main.port(), "/api/status?session=main").status, 200u);
    EXPECT_EQ(get(only_main.port(), "/api/status?session=other").status, 404u);
    const std::string upgrade =
        "GET /ws?session=other HTTP/1.1\r\nHost: localhost\r\nUpgrade: websocket\r\nConnection: "
        "Upgrade\r\n"
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";
    const std::string reply = raw(only_main.port(), upgrade);
    EXPECT_NE(reply.find("404"), std::string::npos) << reply;
    EXPECT_NE(reply.find("only main"), std::string::npos) << reply;
  }
  World w(44100, {}, true, 2, 0.5);
  EXPECT_EQ(get(w.port(), "/api/status?session=../etc").status, 400u);
  EXPECT_EQ(get(w.port(), "/api/status?session=" + std::string(41, 'a')).status, 400u);
  EXPECT_EQ(get(w.port(), "/api/status?session=never").status, 404u);  // status does not create
  const auto open_viewer = [&](asio::io_context& ioc, const std::string& name) {
    auto ws = std::make_unique<websocket::stream<tcp::socket>>(ioc);
    ws->next_layer().connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), w.port()));
    beast::error_code ec;
    ws->handshake("localhost", "/ws?session=" + name, ec);
    return ec ? nullptr : std::move(ws);
  };
  asio::io_context ioc;
  auto x = open_viewer(ioc, "x");
  auto y = open_viewer(ioc, "y");
  ASSERT_TRUE(x && y);
  EXPECT_EQ(open_viewer(ioc, "z"), nullptr);  // past max_sessions = 2 named ones
  const std::string reply =
      raw(w.port(),
          "GET /ws?session=z HTTP/1.1\r\nHost: localhost\r\nUpgrade: websocket\r\n"
          "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
          "Sec-WebSocket-Version: 13\r\n\r\n");
  EXPECT_NE(reply.find("503"), std::string::npos) << reply;
  EXPECT_NE(reply.find("too many sessions"), std::string::npos) << reply;
  // x is left: closed after 0.5 s unused (the sweep runs each second); y is still watched.
  x->close(websocket::close_code::normal);
  x.reset();
  bool gone = false;
  for (int i = 0; i < 40 && !gone; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    gone = get(w.port(), "/api/status?session=x").status == 404u;
  }
  EXPECT_TRUE(gone);
  EXPECT_EQ(get(w.port(), "/api/status?session=y").status, 200u);
  EXPECT_EQ(get(w.port(), "/api/status?session=main").status, 200u);  // main is never closed
  EXPECT_EQ(w.server->counters().sessions, 2u);
  auto z = open_viewer(ioc, "z");  // room again
  EXPECT_NE(z, nullptr);
  y->close(websocket::close_code::normal);
  if (z) z->close(websocket::close_code::normal);
}

TEST(Server, HostileInputGetsAnAnswerOrAClosedSocketAndTheServerGoesOn) {
  World w;
  EXPECT_NE(raw(w.port(), "GARBAGE\r\n\r\n").find("400"), std::string::npos);
  EXPECT_NE(
      raw(w.port(), "GET / HTTP/1.1\r\nX-Big: " + std::string(20000, 'a') + "\r\n\r\n").find("400"),
      std::string::npos);
  EXPECT_NE(raw(w.port(), "GET / HTTP/1.1\r\nContent-Length: 999999999\r\n\r\n").find("400"),
            std::string::npos);
  // Audio sockets that break the protocol are closed with a reason.
  auto audio_session = [&](const std::function<void(websocket::stream<tcp::socket>&)>& send) {
    asio::io_context ioc;
    websocket::stream<tcp::socket> ws(ioc);
    ws.next_layer().connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), w.port()));
    ws.handshake("localhost", "/ws/audio");
    send(ws);
    beast::flat_buffer buf;
    beast::error_code ec;
    ws.read(buf, ec);
    return ec == websocket::error::closed ? std::string(ws.reason().reason.c_str())
                                          : "not closed: " + ec.message();
  };
  const auto text = [](websocket::stream<tcp::socket>& ws, const std::string& t) {
    ws.text(true);
    ws.write(asio::buffer(t));
  };
  EXPECT_NE(audio_session([&](auto& ws) { text(ws, "{not json"); }).find("JSON"),
            std::string::npos);
  EXPECT_NE(
      audio_session([&](auto& ws) { text(ws, R"({"rate": 5, "channels": 1})"); }).find("rate"),
      std::string::npos);
  EXPECT_NE(audio_session([&](auto& ws) {
              text(ws, R"({"rate": 48000, "format": "mp3"})");
            }).find("format"),
            std::string::npos);
  EXPECT_NE(audio_session([&](auto& ws) {
              ws.binary(true);
              ws.write(asio::buffer(std::string(64, 'x')));
            }).find("header"),
            std::string::npos);
  EXPECT_NE(audio_session([&](auto& ws) {
              text(ws, R"({"rate": 48000, "channels": 2, "format": "f32"})");
              ws.binary(true);
              ws.write(asio::buffer(std::string(12, '\0')));  // 1.5 stereo float frames
            }).find("whole"),
            std::string::npos);
  // NaN samples are not an error: they become silence, and the socket stays open.
  const auto before = status(w.port()).at("audio").at("samples_in").get<std::uint64_t>();
  {
    asio::io_context ioc;
    websocket::stream<tcp::socket> ws(ioc);
    ws.next_layer().connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), w.port()));
    ws.handshake("localhost", "/ws/audio");
    text(ws, R"({"rate": 48000, "channels": 1, "format": "f32"})");
    ws.binary(true);
    const std::vector<float> nan(480, std::nanf(""));
    ws.write(asio::buffer(nan.data(), nan.size() * 4));
    ws.write(asio::buffer(nan.data(), nan.size() * 4));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    EXPECT_TRUE(ws.is_open());
    ws.close(websocket::close_code::normal);
  }
  EXPECT_EQ(status(w.port()).at("audio").at("samples_in").get<std::uint64_t>(), before + 960);
  const auto s = status(w.port());
  EXPECT_GE(s.at("bad_requests").get<int>(), 3);
  EXPECT_GE(s.at("bad_messages").get<int>(), 5);
  EXPECT_EQ(get(w.port(), "/").status, 200u);
}

TEST(AvatarFetch, ForbiddenAddressClasses) {
  for (const char* a : {"127.0.0.1", "127.9.9.9", "10.1.2.3", "172.16.0.1", "172.31.255.255",
                        "192.168.1.1", "169.254.169.254", "100.64.0.1", "0.0.0.0", "224.0.0.1",
                        "255.255.255.255", "::1", "::", "fe80::1", "fc00::1", "fd00:ec2::254",
                        "::ffff:127.0.0.1", "::ffff:10.0.0.1", "ff02::1"})
    EXPECT_TRUE(is_forbidden_address(a)) << a;
  for (const char* a : {"8.8.8.8", "93.184.216.34", "172.32.0.1", "192.169.0.1", "2606:4700::1111",
                        "::ffff:8.8.8.8"})
    EXPECT_FALSE(is_forbidden_address(a)) << a;
  EXPECT_FALSE(is_forbidden_address("not an address"));
}

TEST(AvatarFetch, RefusesWhatIsNotAnHttpGlbFromAPublicAddress) {
  const auto err = [](const std::string& url, const FetchPolicy& p = {}) {
    try {
      (void)fetch_avatar(url, p);
    } catch (const dancecraft::Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(err("file:///etc/passwd").find("only http"), std::string::npos);
  EXPECT_NE(err("ftp://example.com/a.glb").find("only http"), std::string::npos);
  EXPECT_NE(
      err("http://169.254.169.254/latest/meta-data/").find("refused to connect to 169.254.169.254"),
      std::string::npos);
  EXPECT_NE(err("http://127.0.0.1:9/a.glb").find("refused to connect to 127.0.0.1"),
            std::string::npos);
  EXPECT_NE(err("http://[::1]:9/a.glb").find("refused to connect to ::1"), std::string::npos);
  World w;  // a loopback server with the shared avatars, allowed by name below
  FetchPolicy allow;
  allow.allow_addresses = {"127.0.0.1"};
  const std::string base = "http://127.0.0.1:" + std::to_string(w.port());
  const std::string glb = fetch_avatar(base + "/avatars/khronos-cesiumman.glb", allow);
  EXPECT_EQ(glb, get(w.port(), "/avatars/khronos-cesiumman.glb").body);
  EXPECT_NE(err(base + "/", allow).find("not a glTF binary"), std::string::npos);
  EXPECT_NE(err(base + "/avatars/missing.glb", allow).find("404"), std::string::npos);
  FetchPolicy small = allow;
  small.max_bytes = 1000;
  EXPECT_NE(err(base + "/avatars/khronos-cesiumman.glb", small).find("larger than"),
            std::string::npos);
  EXPECT_NO_THROW(check_glb(glb, "cesium"));
  std::string truncated = glb.substr(0, glb.size() - 10);
  EXPECT_NE(error_of([&] { check_glb(truncated, "cut.glb"); }).find("cut.glb"), std::string::npos);
}

// A GLB of one JSON chunk (no binary chunk), padded as the spec asks.
std::string glb_of(std::string json) {
  while (json.size() % 4) json += ' ';
  const auto u32 = [](std::uint32_t v) {
    return std::string(reinterpret_cast<const char*>(&v), 4);
  };
  return "glTF" + u32(2) + u32(static_cast<std::uint32_t>(12 + 8 + json.size())) +
         u32(static_cast<std::uint32_t>(json.size())) + "JSON" + json;
}

// The whole file is imported, not only its header: a consistent header around a broken or
// rigless glTF is refused, naming the source; every avatar in the data passes.
TEST(AvatarFetch, ChecksTheWholeGlbAndThatItHasARig) {
  const std::string rigless = glb_of(
      R"({"asset":{"version":"2.0"},"nodes":[{"name":"box"}],"scenes":[{"nodes":[0]}],"scene":0})");
  EXPECT_NO_THROW(check_glb(rigless, "box.glb"));  // the header alone is fine
  const std::string e1 = error_of([&] { check_avatar(rigless, "box.glb"); });
  EXPECT_NE(e1.find("box.glb"), std::string::npos) << e1;
  EXPECT_NE(e1.find("rig"), std::string::npos) << e1;
  const std::string broken = glb_of(
      R"({"asset":{"version":"2.0"},"nodes":[{"children":[7]}],"skins":[{"joints":[0,9]}]})");
  const std::string e2 = error_of([&] { check_avatar(broken, "broken.glb"); });
  EXPECT_NE(e2.find("broken.glb"), std::string::npos) << e2;
  const std::string junk = glb_of("{not json at all");
  EXPECT_NE(error_of([&] { check_avatar(junk, "junk.glb"); }).find("junk.glb"), std::string::npos);
  for (const auto& f :
       std::filesystem::directory_iterator(dancecraft::core::default_data_dir() / "avatars")) {
    const std::string ext = f.path().extension().string();
    if (ext != ".glb" && ext != ".vrm") continue;
    std::ifstream in(f.path(), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NO_THROW(check_avatar(bytes, f.path().filename().string())) << f.path();
  }
}

// A one-shot HTTP server on 127.0.0.1 that answers one request with a redirect to `to`.
struct Redirector {
  asio::io_context ioc;
  tcp::acceptor acceptor{ioc, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0)};
  std::atomic<bool> served{false};
  std::thread thread;
  explicit Redirector(std::string to) {
    thread = std::thread([this, to = std::move(to)] {
      beast::error_code ec;
      tcp::socket s(ioc);
      acceptor.accept(s, ec);
      served = true;
      if (ec) return;
      beast::flat_buffer buf;
      http::request<http::string_body> req;
      http::read(s, buf, req, ec);
      http::response<http::string_body> r{http::status::found, 11};
      r.set(http::field::location, to);
      r.keep_alive(false);
      r.prepare_payload();
      http::write(s, r, ec);
    });
  }
  ~Redirector() {
    if (!served) {  // nobody came: wake the blocking accept with a connection of our own
      asio::io_context c;
      tcp::socket s(c);
      beast::error_code ec;
      s.connect(acceptor.local_endpoint(), ec);
    }
    thread.join();
  }
  std::string url() const {
    return "http://127.0.0.1:" + std::to_string(acceptor.local_endpoint().port()) + "/me.glb";
  }
};

TEST(AvatarFetch, ChecksTheAddressOfEveryRedirect) {
  World w;  // serves the shared avatars on 127.0.0.1 and, being loopback, is reachable as 127.0.0.2
            // too
  FetchPolicy allow;
  allow.allow_addresses = {"127.0.0.1"};  // the first hop is allowed, 127.0.0.2 is not
  const std::string avatar = "/avatars/khronos-cesiumman.glb";
  {
    Redirector r("http://127.0.0.1:" + std::to_string(w.port()) + avatar);
    EXPECT_EQ(fetch_avatar(r.url(), allow).substr(0, 4),
              "glTF");  // an allowed redirect is followed
  }
  {
    Redirector r("http://127.0.0.2:" + std::to_string(w.port()) + avatar);
    const std::string e = error_of([&] { (void)fetch_avatar(r.url(), allow); });
    EXPECT_NE(e.find("refused to connect to 127.0.0.2"), std::string::npos) << e;
  }
  {
    Redirector r("http://169.254.169.254/latest/meta-data/");
    const std::string e = error_of([&] { (void)fetch_avatar(r.url(), allow); });
    EXPECT_NE(e.find("refused to connect to 169.254.169.254"), std::string::npos) << e;
  }
  {
    Redirector r("file:///etc/passwd");
    EXPECT_FALSE(error_of([&] { (void)fetch_avatar(r.url(), allow); }).empty());
  }
}

TEST(Server, FetchesAVisitorsAvatarOnlyWhereThePolicyAllows) {
  World strict;  // default policy: its own loopback address is refused
  const std::string self_url =
      "http://127.0.0.1:" + std::to_string(strict.port()) + "/avatars/khronos-cesiumman.glb";
  const Reply refused = get(strict.port(), "/api/avatar?url=" + self_url);
  EXPECT_EQ(refused.status, 403u);
  // A generic answer: the addresses tried (what an SSRF probe wants to learn) go to the log only.
  EXPECT_EQ(refused.body.find("127.0.0.1"), std::string::npos) << refused.body;
  EXPECT_EQ(status(strict.port()).at("refusals").at("avatar fetch refused").get<int>(), 1);
  EXPECT_EQ(get(strict.port(), "/api/avatar").status, 400u);
  World open(44100, {"127.0.0.1"});
  const std::string url = "http%3A%2F%2F127.0.0.1%3A" + std::to_string(open.port()) +
                          "%2Favatars%2Fkhronos-cesiumman.glb";
  const Reply ok = get(open.port(), "/api/avatar?url=" + url);
  EXPECT_EQ(ok.status, 200u);
  EXPECT_EQ(ok.type, "model/gltf-binary");
  EXPECT_EQ(ok.body.substr(0, 4), "glTF");
}

TEST(Server, RefusesAnAddressItCannotListenOn) {
  World w;
  ServerOptions o;
  o.port = w.port();  // taken
  EXPECT_THROW(Server(o, *w.stage), dancecraft::Error);
}

}  // namespace
}  // namespace dancecraft::server
