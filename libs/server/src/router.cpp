#include "router.hpp"

#include <algorithm>
#include <iostream>
#include <nlohmann/json.hpp>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/bvh.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "static_files.hpp"

namespace dancecraft::server {

namespace websocket = beast::websocket;

TextResponse text_response(http::status status, unsigned version, std::string body,
                           bool keep_alive) {
  TextResponse r{status, version};
  r.set(http::field::server, "dancecraft");
  r.set(http::field::content_type, "text/plain; charset=utf-8");
  r.set(http::field::cache_control, "no-store");
  r.body() = std::move(body) + "\n";
  r.keep_alive(keep_alive);
  r.prepare_payload();
  return r;
}

namespace {

// Beast 1.74 speaks boost::string_view.
std::string_view sv(beast::string_view s) { return {s.data(), s.size()}; }

// A refusal: counted by reason, logged (rate-limited), answered in plain text.
TextResponse refused(Server::Impl& server, const Request& req, const Peer& peer, Refusal reason,
                     http::status status, const std::string& why) {
  server.refuse(reason, peer.address + " " + std::string(req.method_string()) + " " +
                            std::string(sv(req.target()).substr(0, 100)) + ": " + why);
  return text_response(status, req.version(), why);
}

TextResponse json_response(const Request& req, std::string body, bool any_origin = false) {
  TextResponse r{http::status::ok, req.version()};
  r.set(http::field::server, "dancecraft");
  r.set(http::field::content_type, "application/json");
  r.set(http::field::cache_control, "no-store");
  // Read by pages served from another edge (a page that failed over reads its new edge).
  if (any_origin) r.set(http::field::access_control_allow_origin, "*");
  r.body() = std::move(body);
  r.keep_alive(req.keep_alive());
  r.prepare_payload();
  return r;
}

// A file, streamed from disk (HEAD: its headers only).
Reply file_reply(const Request& req, const FoundFile& f) {
  if (req.method() == http::verb::head) {
    EmptyResponse r{http::status::ok, req.version()};
    r.set(http::field::server, "dancecraft");
    r.set(http::field::content_type, f.content_type);
    r.content_length(f.size);
    r.keep_alive(req.keep_alive());
    return r;
  }
  beast::error_code ec;
  http::file_body::value_type body;
  body.open(f.path.c_str(), beast::file_mode::scan, ec);
  if (ec)
    return text_response(http::status::not_found, req.version(), "not found", req.keep_alive());
  FileResponse r{std::piecewise_construct, std::make_tuple(std::move(body)),
                 std::make_tuple(http::status::ok, req.version())};
  r.set(http::field::server, "dancecraft");
  r.set(http::field::content_type, f.content_type);
  r.keep_alive(req.keep_alive());
  r.prepare_payload();
  return r;
}

std::optional<std::uint32_t> since_of(std::string_view target) {
  const std::string s = query_value(target, "since");
  if (s.empty() || s.size() > 10 ||
      !std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return std::nullopt;
  const unsigned long long v = std::stoull(s);
  if (v > 0xffffffffull) return std::nullopt;
  return static_cast<std::uint32_t>(v);
}

// The target without its ?token= (the page the operator's QR code opens, once the cookie is set).
std::string without_token(std::string_view target) {
  const auto q = target.find('?');
  if (q == std::string_view::npos) return std::string(target);
  std::string out(target.substr(0, q));
  std::string_view rest = target.substr(q + 1);
  char sep = '?';
  while (!rest.empty()) {
    const auto amp = rest.find('&');
    const std::string_view pair = rest.substr(0, amp);
    rest = amp == std::string_view::npos ? std::string_view{} : rest.substr(amp + 1);
    if (pair.substr(0, pair.find('=')) == "token" || pair.empty()) continue;
    out += sep;
    out += pair;
    sep = '&';
  }
  return out;
}

}  // namespace

Reply route(Server::Impl& server, const Request& req, const Peer& peer) {
  const std::string_view target = sv(req.target());
  const std::string path(target.substr(0, target.find('?')));
  const std::string_view host = sv(req[http::field::host]);
  if (!server.access->host_allowed(host))
    return refused(server, req, peer, Refusal::kBadHost, http::status::misdirected_request,
                   "this server does not serve that host name");
  const std::string query_token = query_value(target, "token");
  const bool op =
      server.access->is_operator(sv(req[http::field::authorization]), sv(req[http::field::cookie]),
                                 query_token, peer.loopback, host);
  if (!query_token.empty() && !op)
    return refused(server, req, peer, Refusal::kNotOperator, http::status::forbidden,
                   "wrong operator token");

  if (websocket::is_upgrade(req)) {
    if (path != "/ws" && path != "/ws/audio")
      return refused(server, req, peer, Refusal::kUnknownSocket, http::status::not_found,
                     "no socket at " + path.substr(0, 80));
    const SocketKind kind = path == "/ws" ? SocketKind::kViewer : SocketKind::kAudio;
    const std::vector<std::string> edges =
        kind == SocketKind::kViewer ? server.edge_origins() : std::vector<std::string>{};
    if (!server.access->origin_allowed(sv(req[http::field::origin]), host, edges))
      return refused(server, req, peer, Refusal::kBadOrigin, http::status::forbidden,
                     "a page from another site may not open this socket");
    if (kind == SocketKind::kAudio && server.edge)
      return refused(server, req, peer, Refusal::kBadSession, http::status::not_found,
                     "an edge takes no audio: send it to the gathering's conductor");
    if (kind == SocketKind::kAudio && !op)
      return refused(server, req, peer, Refusal::kNotOperator, http::status::forbidden,
                     "audio input is the operator's: open the operator's link (or QR code) the "
                     "server printed");
    http::status status = http::status::ok;
    std::string why;
    SessionPtr session = server.session_for(target, true, peer, op, status, why);
    if (!session) return refused(server, req, peer, Refusal::kBadSession, status, why);
    if (kind == SocketKind::kAudio && !session->audio_sources.empty())
      return refused(server, req, peer, Refusal::kAudioBusy, http::status::conflict,
                     "session '" + session->name + "' already has an audio source");
    return Upgrade{kind, std::move(session),
                   kind == SocketKind::kViewer ? since_of(target) : std::nullopt};
  }
  if (req.method() != http::verb::get && req.method() != http::verb::head) {
    TextResponse r = refused(server, req, peer, Refusal::kMethod, http::status::method_not_allowed,
                             "GET or HEAD only");
    r.set(http::field::allow, "GET, HEAD");
    return r;
  }
  if (!query_token.empty()) {
    // The operator's link: the secret becomes an HttpOnly cookie, and the page loads without it
    // in its address (so it is not left in the history or sent on as a Referer).
    TextResponse r =
        text_response(http::status::see_other, req.version(), "operator", req.keep_alive());
    r.set(http::field::location, without_token(target));
    r.set(http::field::set_cookie, std::string(kOperatorCookie) + "=" + server.access->token() +
                                       "; Path=/; HttpOnly; SameSite=Strict" +
                                       (server.tls ? "; Secure" : ""));
    return r;
  }
  if (path == "/api/avatar") {
    const std::string url = query_value(target, "url");
    if (url.empty())
      return refused(server, req, peer, Refusal::kFetchRefused, http::status::bad_request,
                     "/api/avatar needs ?url=<http(s) URL of a .vrm or .glb>");
    if (server.fetching >= server.options.max_fetches)
      return refused(server, req, peer, Refusal::kServerFull, http::status::service_unavailable,
                     "too many avatar fetches at once; try again");
    if (!server.addresses.take(peer.key, Hold::kFetch))
      return refused(server, req, peer, Refusal::kAddressBusy, http::status::too_many_requests,
                     "this address is fetching avatars already; wait for them");
    Deferred d;
    d.own_thread = true;
    d.slot = AddressTicket(&server.addresses, peer.key, Hold::kFetch);
    d.work = [&server, url, version = req.version(), keep = req.keep_alive(),
              address = peer.address] {
      try {
        TextResponse r{http::status::ok, version};
        r.set(http::field::server, "dancecraft");
        r.set(http::field::content_type, "model/gltf-binary");
        r.body() = fetch_avatar(url, server.options.fetch);
        r.keep_alive(keep);
        r.prepare_payload();
        return r;
      } catch (const FetchError& e) {
        // The detail (addresses, the remote's answer) goes to the log, not to the client.
        server.refuse(Refusal::kFetchRefused, address + " /api/avatar: " + e.what());
        return text_response(static_cast<http::status>(e.http_status()), version,
                             std::string(e.client_message()), keep);
      } catch (const Error& e) {
        server.refuse(Refusal::kFetchRefused, address + " /api/avatar: " + e.what());
        return text_response(
            http::status::forbidden, version,
            "cannot use that avatar URL (it must be a public http(s) .vrm or .glb with a rig)",
            keep);
      }
    };
    return d;
  }
  SessionPtr session;
  if (path == "/api/status" || path == "/api/export.bvh") {
    http::status status = http::status::ok;
    std::string why;
    session = server.session_for(target, false, peer, op, status, why);
    if (!session) return refused(server, req, peer, Refusal::kBadSession, status, why);
  }
  if (path == "/api/status") {
    return json_response(req, server.status_json(*session, op), true);
  }
  if (path == "/api/edges")
    return json_response(
        req, server.options.edges ? server.options.edges->json() : R"({"edges":[]})", true);
  if (path == "/api/sessions") {
    if (!op)
      return refused(server, req, peer, Refusal::kNotOperator, http::status::forbidden,
                     "the session list is the operator's");
    return json_response(req, server.sessions_json());
  }
  if (path == "/api/export.bvh") {
    if (!op)
      return refused(server, req, peer, Refusal::kNotOperator, http::status::forbidden,
                     "the export is the operator's");
    if (!session->stage)
      return refused(server, req, peer, Refusal::kBadSession, http::status::not_found,
                     "an edge keeps no recording: export from the gathering's conductor");
    // Up to ten minutes of frames to text: off the network thread.
    Deferred d;
    d.work = [session, version = req.version(), keep = req.keep_alive(),
              head = req.method() == http::verb::head] {
      TextResponse r{http::status::ok, version};
      r.set(http::field::server, "dancecraft");
      r.set(http::field::content_type, "application/octet-stream");
      r.set(http::field::content_disposition, "attachment; filename=\"dancecraft.bvh\"");
      r.set(http::field::cache_control, "no-store");
      r.body() = motion::write_bvh(motion::canonical::skeleton(),
                                   synth::to_motion(session->stage->recorded()));
      r.keep_alive(keep);
      r.prepare_payload();
      if (head) r.body().clear();  // the length stays that of the body
      return r;
    };
    return d;
  }
  if (path == "/api/avatars") {
    nlohmann::json list = nlohmann::json::array();
    for (const std::string& name : list_avatars(server.options.avatars_dir))
      list.push_back({{"name", name}, {"url", "/avatars/" + name}});
    return json_response(req, list.dump());
  }
  const std::optional<FoundFile> f = path.rfind("/avatars/", 0) == 0
                                         ? find_avatar(server.options.avatars_dir, path.substr(9))
                                         : find_static(server.options.web_root, path);
  if (!f) {
    return text_response(http::status::not_found, req.version(),
                         "not found: " + path.substr(0, 200), req.keep_alive());
  }
  return file_reply(req, *f);
}

}  // namespace dancecraft::server
