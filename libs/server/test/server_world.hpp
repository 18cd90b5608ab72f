#pragma once
// The server on loopback for the server's tests: a tiny library of test clips, the SLERP
// fallback, the shared analyzer models, a web folder of its own, and plain clients (HTTP
// GET, raw bytes) to talk to it.
#include "dancecraft/server/server.hpp"

#include <unistd.h>

#include <utility>  // before Boost 1.74's asio (it uses std::exchange unincluded)

#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "../../synth/test/synth_test_clips.hpp"
#include "dancecraft/audio/audio_buffer.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/bvh.hpp"
#include "dancecraft/testing/error_of.hpp"

namespace dancecraft::server::test {

namespace fs = std::filesystem;
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using motion::ClipKind;

const fs::path kData = DANCECRAFT_TEST_DATA;

struct World {
  motion::Library lib;
  std::vector<synth::Segment> segments;
  std::shared_ptr<const inbetween::TransitionGenerator> slerp =
      std::make_shared<inbetween::TransitionGenerator>("/nonexistent/weights.safetensors");
  std::shared_ptr<const analysis::AnalyzerModels> models =
      analysis::load_analyzer_models(core::resolve_models_dir(std::nullopt));
  // One folder per process: ctest runs these tests in parallel, and a World that ends removes
  // its folder (a shared one vanished under another test: a 404 for "/").
  fs::path web =
      fs::temp_directory_path() / ("dancecraft_server_test_web_" + std::to_string(getpid()));
  std::unique_ptr<Stage> stage;
  std::unique_ptr<Server> server;

  // `sessions`: named sessions allowed (a factory like serve's), with these limits.
  explicit World(double rate = 44100, std::vector<std::string> fetch_allow = {},
                 bool sessions = false, std::size_t max_sessions = 64, double idle_s = 60,
                 const std::function<void(ServerOptions&)>& tweak = {}) {
    lib.clips.push_back(synth::test::clip("d/a", ClipKind::kDance, "salsa",
                                          synth::test::flapping(0.5f, 20.0f, 1.4f)));
    lib.clips.push_back(synth::test::clip("d/b", ClipKind::kDance, "waltz",
                                          synth::test::flapping(1.0f, 20.0f, 1.2f)));
    lib.clips.push_back(
        synth::test::clip("i/stand", ClipKind::kIdle, "idle", synth::test::flapping(0.0f, 10.0f)));
    segments = synth::cut_segments(lib);
    fs::create_directories(web);
    std::ofstream(web / "index.html") << "<!doctype html><title>DanceCraft</title>";
    stage = std::make_unique<Stage>(lib, segments, slerp, models, rate);
    ServerOptions o;
    o.port = 0;
    o.web_root = web;
    o.avatars_dir = kData / "avatars";
    o.fetch.allow_addresses = std::move(fetch_allow);
    o.max_sessions = max_sessions;
    o.session_idle_s = idle_s;
    if (tweak) tweak(o);
    StageFactory factory;
    if (sessions)
      factory = [this](const std::string&) {
        return std::make_unique<Stage>(lib, segments, slerp, models, 48000.0);
      };
    server = std::make_unique<Server>(o, *stage, LoopedAudio{}, factory);
    server->start();
  }
  ~World() {
    server->stop();
    fs::remove_all(web);
  }
  unsigned short port() const { return server->port(); }
};

struct Reply {
  unsigned status = 0;
  std::string body, type, cookie, location;
};

// One request, Host localhost unless `headers` say otherwise.
inline Reply get(unsigned short port, const std::string& target, http::verb verb = http::verb::get,
                 const std::vector<std::pair<http::field, std::string>>& headers = {}) {
  asio::io_context ioc;
  beast::tcp_stream s(ioc);
  s.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  http::request<http::string_body> req{verb, target, 11};
  req.set(http::field::host, "localhost");
  for (const auto& [f, v] : headers) req.set(f, v);
  http::write(s, req);
  beast::flat_buffer buf;
  http::response_parser<http::string_body> p;
  p.body_limit(64 * 1024 * 1024);
  if (verb == http::verb::head) p.skip(true);
  http::read(s, buf, p);
  const auto& r = p.get();
  return {r.result_int(), r.body(), std::string(r[http::field::content_type]),
          std::string(r[http::field::set_cookie]), std::string(r[http::field::location])};
}

// Sends raw bytes and returns whatever comes back before the server closes the connection.
inline std::string raw(unsigned short port, const std::string& bytes) {
  asio::io_context ioc;
  tcp::socket s(ioc);
  s.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  asio::write(s, asio::buffer(bytes));
  std::string out;
  beast::error_code ec;
  char chunk[4096];
  for (;;) {
    const std::size_t n = s.read_some(asio::buffer(chunk), ec);
    if (ec) break;
    out.append(chunk, n);
  }
  return out;
}

using testing_support::error_of;

inline nlohmann::json status(unsigned short port) {
  return nlohmann::json::parse(get(port, "/api/status").body);
}

}  // namespace dancecraft::server::test
