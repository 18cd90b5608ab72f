// The server on an open network (issue 25): a stranger's audio, session list, export, new
// sessions and cross-origin or rebinding requests are refused; the operator's (by bearer
// token, by the QR link's cookie, or as the kiosk's own loopback page) are served; one audio
// source per session; and an input that once ended the process is a counted refusal.
#include <gtest/gtest.h>

#include "server_world.hpp"

namespace dancecraft::server {
namespace {

using namespace test;

using Answer = Reply;

// A request with extra headers.
Answer ask(unsigned short port, const std::string& target,
           const std::vector<std::pair<http::field, std::string>>& headers = {},
           http::verb verb = http::verb::get) {
  return get(port, target, verb, headers);
}

// Opens a WebSocket; returns "" when upgraded, else the HTTP status line's code and body.
std::string upgrade(unsigned short port, const std::string& target, const std::string& origin = "",
                    const std::string& authorization = "",
                    std::unique_ptr<websocket::stream<tcp::socket>>* keep = nullptr) {
  // A kept socket must not outlive its io_context: one for the whole test program
  // (synchronous calls need no run()).
  static asio::io_context ioc;
  auto ws = std::make_unique<websocket::stream<tcp::socket>>(ioc);
  ws->next_layer().connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  ws->set_option(websocket::stream_base::decorator([&](websocket::request_type& r) {
    if (!origin.empty()) r.set(http::field::origin, origin);
    if (!authorization.empty()) r.set(http::field::authorization, authorization);
  }));
  websocket::response_type res;
  beast::error_code ec;
  ws->handshake(res, "localhost", target, ec);
  if (!ec) {
    if (keep) *keep = std::move(ws);
    return "";
  }
  return "declined: " + ec.message();
}

// An upgrade that should be refused: the raw answer (status line, headers and body).
std::string refusal(unsigned short port, const std::string& target, const std::string& origin = "",
                    const std::string& authorization = "") {
  std::string req = "GET " + target +
                    " HTTP/1.1\r\nHost: localhost\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                    "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n";
  if (!origin.empty()) req += "Origin: " + origin + "\r\n";
  if (!authorization.empty()) req += "Authorization: " + authorization + "\r\n";
  return raw(port, req + "\r\n");
}

// A World whose loopback clients are strangers, as phones on the venue's network are.
World strangers_world(bool sessions = true) {
  return World(44100, {}, sessions, 64, 60, [](ServerOptions& o) {
    o.local_operator = false;
    o.operator_token = std::string(32, 'k');
  });
}

const std::string kBearer = "Bearer " + std::string(32, 'k');

TEST(ServerRoles, AStrangerCannotSteerTheKiosk) {
  World w = strangers_world();
  EXPECT_NE(refusal(w.port(), "/ws/audio").find("403"), std::string::npos);
  EXPECT_NE(refusal(w.port(), "/ws/audio?session=main").find("operator"), std::string::npos);
  EXPECT_EQ(ask(w.port(), "/api/sessions").status, 403u);
  EXPECT_EQ(ask(w.port(), "/api/export.bvh").status, 403u);
  EXPECT_EQ(ask(w.port(), "/api/status?token=" + std::string(32, 'x')).status,
            403u);  // a guessed token
  // A stranger cannot make a session (each is a dancer and an analyzer); watching main is open.
  EXPECT_NE(refusal(w.port(), "/ws?session=spam1").find("404"), std::string::npos);
  EXPECT_EQ(upgrade(w.port(), "/ws"), "");
  EXPECT_EQ(ask(w.port(), "/api/status").status, 200u);
  EXPECT_FALSE(nlohmann::json::parse(ask(w.port(), "/api/status").body).at("operator").get<bool>());
  const nlohmann::json s = nlohmann::json::parse(ask(w.port(), "/api/status").body);
  EXPECT_GE(s.at("refusals").at("not the operator").get<int>(), 4);
  EXPECT_GE(s.at("refusals").at("bad session").get<int>(), 1);
}

TEST(ServerRoles, TheOperatorIsServedByTokenCookieOrAsTheKiosksOwnPage) {
  World w = strangers_world();
  EXPECT_EQ(ask(w.port(), "/api/sessions", {{http::field::authorization, kBearer}}).status, 200u);
  EXPECT_EQ(ask(w.port(), "/api/export.bvh", {{http::field::authorization, kBearer}}).status, 200u);
  EXPECT_EQ(upgrade(w.port(), "/ws/audio?session=made", "", kBearer),
            "");                                         // the operator makes sessions
  EXPECT_EQ(upgrade(w.port(), "/ws?session=made"), "");  // which anyone may watch
  // The QR code's link: the token becomes an HttpOnly cookie and the page loads without it.
  const Answer link = ask(w.port(), "/?session=made&token=" + std::string(32, 'k'));
  EXPECT_EQ(link.status, 303u);
  EXPECT_EQ(link.location, "/?session=made");
  EXPECT_NE(link.cookie.find("HttpOnly"), std::string::npos);
  EXPECT_NE(link.cookie.find("SameSite=Strict"), std::string::npos);
  const std::string cookie = link.cookie.substr(0, link.cookie.find(';'));
  EXPECT_EQ(ask(w.port(), "/api/sessions", {{http::field::cookie, cookie}}).status, 200u);
  EXPECT_TRUE(
      nlohmann::json::parse(ask(w.port(), "/api/status", {{http::field::cookie, cookie}}).body)
          .at("operator")
          .get<bool>());
  // The kiosk's own page (the default): a loopback peer asking for localhost.
  World kiosk;
  EXPECT_EQ(ask(kiosk.port(), "/api/sessions").status, 200u);
  EXPECT_EQ(upgrade(kiosk.port(), "/ws/audio"), "");
  EXPECT_EQ(ask(kiosk.port(), "/api/sessions", {{http::field::host, "192.168.7.7:8080"}}).status,
            403u);
}

TEST(ServerRoles, OtherSitesPagesAndRebindingNamesAreRefused) {
  World w;  // the kiosk: its own page is the operator, so only Origin and Host protect it
  EXPECT_NE(refusal(w.port(), "/ws/audio", "http://evil.example").find("403"), std::string::npos);
  EXPECT_NE(refusal(w.port(), "/ws", "http://evil.example").find("another site"),
            std::string::npos);
  EXPECT_NE(refusal(w.port(), "/ws/audio", "null").find("403"), std::string::npos);
  EXPECT_EQ(upgrade(w.port(), "/ws/audio", "http://localhost"),
            "");  // its own page (Host: localhost)
  EXPECT_EQ(ask(w.port(), "/", {{http::field::host, "rebind.attacker.example:8080"}}).status, 421u);
  EXPECT_EQ(
      ask(w.port(), "/api/export.bvh", {{http::field::host, "rebind.attacker.example"}}).status,
      421u);
  EXPECT_EQ(ask(w.port(), "/", {{http::field::host, "192.168.7.7:8080"}}).status,
            200u);  // a phone by IP
  const nlohmann::json s = status(w.port());
  EXPECT_EQ(s.at("refusals").at("foreign origin").get<int>(), 3);
  EXPECT_EQ(s.at("refusals").at("unknown host").get<int>(), 2);
}

TEST(ServerRoles, OneAudioSourceAtATimeAndItsLeavingRestoresTheRate) {
  World w;  // main listens at 44100 Hz
  std::unique_ptr<websocket::stream<tcp::socket>> first;
  ASSERT_EQ(upgrade(w.port(), "/ws/audio", "", "", &first), "");
  first->text(true);
  first->write(asio::buffer(std::string(R"({"rate": 16000, "channels": 1, "format": "s16"})")));
  bool changed = false;
  for (int i = 0; i < 50 && !changed; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    changed = status(w.port()).at("audio").at("rate").get<double>() == 16000;
  }
  EXPECT_TRUE(changed);
  EXPECT_NE(refusal(w.port(), "/ws/audio").find("409"), std::string::npos);
  first->close(websocket::close_code::normal);
  first.reset();
  bool restored = false;
  for (int i = 0; i < 50 && !restored; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const nlohmann::json s = status(w.port());
    restored = s.at("audio").at("rate").get<double>() == 44100 &&
               s.at("audio").at("sources").get<int>() == 0;
  }
  EXPECT_TRUE(restored);
  EXPECT_EQ(upgrade(w.port(), "/ws/audio"), "");  // free again
}

// The input that ended the process before issue 25, and its relatives: each closes that one
// socket with a reason naming the field, and every viewer keeps its frames.
TEST(ServerRoles, AWrongTypeInTheHeaderIsARefusalNotACrash) {
  World w;
  std::unique_ptr<websocket::stream<tcp::socket>> viewer;
  ASSERT_EQ(upgrade(w.port(), "/ws", "", "", &viewer), "");
  const auto reason = [&](const std::string& header) {
    std::unique_ptr<websocket::stream<tcp::socket>> ws;
    if (!upgrade(w.port(), "/ws/audio", "", "", &ws).empty()) return std::string("no upgrade");
    ws->text(true);
    ws->write(asio::buffer(header));
    beast::flat_buffer buf;
    beast::error_code ec;
    ws->read(buf, ec);
    return ec == websocket::error::closed ? std::string(ws->reason().reason.c_str())
                                          : "not closed: " + ec.message();
  };
  EXPECT_NE(reason(R"({"rate": "48000"})").find("field 'rate'"), std::string::npos);
  EXPECT_NE(reason(R"({"rate": 48000, "channels": "two"})").find("field 'channels'"),
            std::string::npos);
  EXPECT_NE(reason(R"({"rate": 48000, "rate": 8000})").find("twice"), std::string::npos);
  EXPECT_NE(reason(R"({"rate": 48000, "format": ["f32"]})").find("field 'format'"),
            std::string::npos);
  EXPECT_NE(reason(R"({"rate": 1e999})").find("not JSON"), std::string::npos);
  // The viewer still gets frames.
  beast::flat_buffer buf;
  for (int i = 0; i < 5; ++i) viewer->read(buf);
  EXPECT_EQ(ask(w.port(), "/").status, 200u);
  EXPECT_EQ(w.server->counters().handler_failures, 0u);
}

// A stage factory that throws something other than dancecraft::Error (a bug, bad_alloc):
// that one request gets a 500, and the server goes on.
TEST(ServerRoles, AHandlerThatThrowsLosesItsConnectionNotTheServer) {
  World w;
  ServerOptions o;
  o.port = 0;
  o.web_root = w.web;
  o.avatars_dir = kData / "avatars";
  Stage stage(w.lib, w.segments, w.slerp, w.models, 48000.0);
  Server s(o, stage, {},
           [](const std::string&) -> std::unique_ptr<Stage> { throw std::logic_error("a bug"); });
  s.start();
  EXPECT_NE(refusal(s.port(), "/ws?session=boom").find("500"), std::string::npos);
  EXPECT_EQ(s.counters().handler_failures, 1u);
  EXPECT_EQ(ask(s.port(), "/").status, 200u);
  EXPECT_EQ(upgrade(s.port(), "/ws"), "");
  s.stop();
}

TEST(ServerRoles, HeadSendsNoBodyAndFilesAreStreamed) {
  World w;
  const std::string big =
      "/avatars/" +
      nlohmann::json::parse(ask(w.port(), "/api/avatars").body).at(0).at("name").get<std::string>();
  const Answer whole = ask(w.port(), big);
  EXPECT_EQ(whole.status, 200u);
  EXPECT_GT(whole.body.size(), 100000u);
  asio::io_context ioc;
  beast::tcp_stream sock(ioc);
  sock.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), w.port()));
  http::request<http::string_body> req{http::verb::head, big, 11};
  req.set(http::field::host, "localhost");
  req.keep_alive(false);
  http::write(sock, req);
  std::string all;
  beast::error_code ec;
  char chunk[4096];
  for (;;) {
    const std::size_t n = sock.socket().read_some(asio::buffer(chunk), ec);
    if (ec) break;
    all.append(chunk, n);
  }
  EXPECT_NE(all.find("Content-Length: " + std::to_string(whole.body.size())), std::string::npos)
      << all.substr(0, 300);
  EXPECT_EQ(all.size(), all.find("\r\n\r\n") + 4);  // headers only
}

TEST(ServerRoles, UnknownSocketsAndMethodsGetAnAnswer) {
  World w;
  EXPECT_NE(refusal(w.port(), "/ws/other").find("404"), std::string::npos);
  EXPECT_EQ(ask(w.port(), "/", {}, http::verb::post).status, 405u);
  EXPECT_EQ(ask(w.port(), "/", {}, http::verb::delete_).status, 405u);
}

}  // namespace
}  // namespace dancecraft::server
