// libFuzzer target for HTTP requests as a stranger sends them: Beast's parser with the
// server's limits, then everything the server decides from the request before it acts: the
// Host and Origin checks, the operator's credentials (bearer, cookie, ?token=), the query
// values (session, since, url), and the static-file lookup. None may crash, and a file found
// must lie inside the served folder.
#include <utility>  // before Boost 1.74's asio (it uses std::exchange unincluded)

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "../libs/server/src/access.hpp"
#include "../libs/server/src/query.hpp"
#include "../libs/server/src/static_files.hpp"

namespace fs = std::filesystem;
namespace http = boost::beast::http;

namespace {
const fs::path& site() {
  static const fs::path root = [] {
    const fs::path dir = fs::temp_directory_path() / "dancecraft_fuzz_http_site";
    fs::create_directories(dir / "web");
    std::ofstream(dir / "web" / "index.html") << "index";
    std::ofstream(dir / "secret.txt") << "secret";
    return dir;
  }();
  return root;
}

const dancecraft::server::Access& access() {
  static const dancecraft::server::Access a = [] {
    dancecraft::server::AccessOptions o;
    o.operator_token = std::string(32, 't');
    o.origins = {"https://dance.example.org"};
    return dancecraft::server::Access(o, "0.0.0.0", 8080);
  }();
  return a;
}
}  // namespace

std::string_view sv(boost::beast::string_view s) { return {s.data(), s.size()}; }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  http::request_parser<http::string_body> parser;
  parser.header_limit(8 * 1024);
  parser.body_limit(64 * 1024);
  parser.eager(true);
  boost::beast::error_code ec;
  parser.put(boost::asio::buffer(data, size), ec);
  if (ec || !parser.is_header_done()) return 0;
  const auto& req = parser.get();
  const std::string_view target = sv(req.target());
  const std::string_view host = sv(req[http::field::host]);
  const auto& a = access();
  const bool allowed = a.host_allowed(host);
  const bool origin =
      a.origin_allowed(sv(req[http::field::origin]), host, {"http://edge.example:8081"});
  const bool op =
      a.is_operator(sv(req[http::field::authorization]), sv(req[http::field::cookie]),
                    dancecraft::server::query_value(target, "token"), (size & 1) != 0, host);
  // Only the token (in one of its three places) or the loopback rule makes the operator.
  const std::string token(32, 't');
  const bool has_token =
      dancecraft::server::bearer_token(sv(req[http::field::authorization])) == token ||
      dancecraft::server::cookie_value(sv(req[http::field::cookie]),
                                       dancecraft::server::kOperatorCookie) == token ||
      dancecraft::server::query_value(target, "token") == token;
  if (op && (size & 1) == 0 && !has_token) std::abort();
  (void)allowed;
  (void)origin;
  for (const char* key : {"session", "since", "url", "token"}) {
    const std::string v = dancecraft::server::query_value(target, key);
    (void)dancecraft::server::valid_session_name(v);
  }
  const std::string path(target.substr(0, target.find('?')));
  const auto f = dancecraft::server::find_static(site() / "web", path);
  if (f && f->path.filename() != "index.html") std::abort();  // escaped the folder
  return 0;
}
