// The session registry: sessions by name, made on first use and closed when idle, and what
// /api/status and /api/sessions say of them.
#include <algorithm>
#include <nlohmann/json.hpp>

#include "dancecraft/core/error.hpp"
#include "server_state.hpp"

namespace dancecraft::server {

SessionPtr Server::Impl::session_for(std::string_view target, bool create, const Peer& peer,
                                     bool op, http::status& status, std::string& why) {
  std::string name = query_value(target, "session");
  if (name.empty()) name = "main";
  if (!valid_session_name(name)) {
    status = http::status::bad_request;
    why = "bad session name (use 1-40 letters, digits, '-' or '_')";
    return nullptr;
  }
  std::unique_lock lock(sessions_mutex);
  if (const auto it = sessions.find(name); it != sessions.end()) return it->second;
  const std::size_t count = sessions.size();
  // Only this thread adds sessions, so the stage is made without holding up the clock.
  lock.unlock();
  if (!create || (!factory && !edge)) {
    status = http::status::not_found;
    why = "no session '" + name + "'" + (factory || edge ? "" : " (this server has only main)");
    return nullptr;
  }
  // A conductor's sessions are the operator's to make (each is a dancer and an analyzer); an
  // edge's are cheap (a frame queue) and any viewer may make one, within its address's budget.
  if (!edge && !op) {
    status = http::status::not_found;
    why = "no session '" + name + "' (yet: its operator starts it)";
    return nullptr;
  }
  if (count > options.max_sessions && edge) {
    // An edge keeps unwatched gatherings only while it has room: a viewer's comes first.
    lock.lock();
    for (auto it = sessions.begin(); it != sessions.end(); ++it)
      if (it->second != main_session && it->second->viewers.empty()) {
        sessions.erase(it);
        break;
      }
    session_count = sessions.size();
    const bool room = sessions.size() <= options.max_sessions;
    lock.unlock();
    if (room) return session_for(target, create, peer, op, status, why);
  }
  if (count > options.max_sessions) {
    status = http::status::service_unavailable;
    why = "too many sessions (" + std::to_string(options.max_sessions) + "); try again later";
    return nullptr;
  }
  if (!op && !addresses.may_make_session(peer.key, std::chrono::steady_clock::now())) {
    status = http::status::too_many_requests;
    why = "this address made too many sessions in the last minute";
    return nullptr;
  }
  auto s = std::make_shared<SessionState>();
  s->name = name;
  if (edge) {  // a viewer's session on an edge: it shows what the conductor sends
    lock.lock();
    sessions.emplace(name, s);
    session_count = sessions.size();
    return s;
  }
  try {
    s->owned = factory(name);
    if (s->owned) s->owned->set_inline_analysis(false);
  } catch (const Error& e) {
    status = http::status::internal_server_error;
    why = std::string("cannot start session '") + name + "': " + e.what();
    return nullptr;
  }
  if (!s->owned) {
    status = http::status::internal_server_error;
    why = "cannot start session '" + name + "'";
    return nullptr;
  }
  s->stage = s->owned.get();
  s->input_rate = s->owned->status().input_rate;
  lock.lock();
  sessions.emplace(name, s);
  session_count = sessions.size();
  return s;
}

void Server::Impl::sweep_idle_sessions() {
  const auto now = std::chrono::steady_clock::now();
  const auto limit = std::chrono::duration<double>(options.session_idle_s);
  std::lock_guard lock(sessions_mutex);
  for (auto it = sessions.begin(); it != sessions.end();) {
    SessionState& s = *it->second;
    if (it->second == main_session || !s.viewers.empty() || !s.audio_sources.empty()) {
      s.idle = false;
    } else if (!s.idle) {
      s.idle = true;
      s.idle_since = now;
    } else if (now - s.idle_since > limit) {
      it = sessions.erase(it);  // its stage goes with the last frame the clock still holds
      continue;
    }
    ++it;
  }
  session_count = sessions.size();
}

std::string Server::Impl::sessions_json() const {
  nlohmann::json list = nlohmann::json::array();
  std::lock_guard lock(sessions_mutex);
  for (const auto& [name, session] : sessions) {
    StageStatus s;
    if (session->stage)
      s = session->stage->status();
    else {
      s.frames = session->last.sequence;
      s.activity = session->last.activity;
      s.music.type = session->last.music_type;
      s.music.tempo_bpm = session->last.tempo_bpm;
    }
    list.push_back({{"name", name},
                    {"viewers", session->viewers.size()},
                    {"audio_sources", session->audio_sources.size()},
                    {"activity", synth::to_string(s.activity)},
                    {"music", analysis::to_string(s.music.type)},
                    {"tempo_bpm", s.music.tempo_bpm},
                    {"frames", s.frames}});
  }
  return nlohmann::json{
      {"sessions", list}, {"max_sessions", options.max_sessions}, {"named_sessions", bool(factory)}}
      .dump();
}

std::string Server::Impl::status_json(const SessionState& session, bool op) const {
  StageStatus s;
  if (session.stage)
    s = session.stage->status();
  else {  // an edge: what the last delivered frame says
    s.frames = static_cast<std::uint32_t>(session.delivered);
    s.time_s = session.last.time_s;
    s.activity = session.last.activity;
    s.music.type = session.last.music_type;
    s.music.tempo_bpm = session.last.tempo_bpm;
    s.music.energy = session.last.energy;
  }
  const analysis::Descriptor& m = s.music;
  nlohmann::json genres = nlohmann::json::object(), moods = nlohmann::json::object();
  for (std::size_t g = 0; g < analysis::kGenreNames.size(); ++g)
    genres[std::string(analysis::kGenreNames[g])] = m.genre[g];
  for (std::size_t g = 0; g < analysis::kMoodNames.size(); ++g)
    moods[std::string(analysis::kMoodNames[g])] = m.mood[g];
  nlohmann::json j = {{"session", session.name},
                      {"sessions", session_count.load()},
                      {"edge", edge},
                      {"frames_delivered", frames_delivered.load()},
                      {"foreign_messages", foreign_messages.load()},
                      {"frames_replayed", frames_replayed.load()},
                      {"frames_unkept", frames_unkept.load()},
                      {"frames", s.frames},
                      {"time_s", s.time_s},
                      {"fps", options.fps},
                      {"activity", synth::to_string(s.activity)},
                      {"clip", s.clip},
                      {"style", s.style},
                      {"routine", s.routine},
                      {"transitions", s.transitions},
                      {"late_switches", s.late_switches},
                      {"music",
                       {{"time_s", m.time_s},
                        {"type", analysis::to_string(m.type)},
                        {"reason", analysis::to_string(m.reason)},
                        {"tempo_bpm", m.tempo_bpm},
                        {"tempo_confidence", m.tempo_confidence},
                        {"beats_per_bar", m.beats_per_bar},
                        {"energy", m.energy},
                        {"loudness_lufs", m.loudness_lufs},
                        {"genre", genres},
                        {"mood", moods}}},
                      {"audio",
                       {{"rate", s.input_rate},
                        {"samples_in", s.samples_in},
                        {"samples_dropped", s.samples_dropped},
                        {"sources", session.audio_sources.size()},
                        {"looped_file", &session == main_session.get() && !looped.mono.empty()}}},
                      {"viewers", session.viewers.size()},
                      {"all_viewers", viewer_count.load()},
                      {"connections", connections.load()},
                      {"frames_sent", frames_sent.load()},
                      {"frames_dropped", frames_dropped.load()},
                      {"bad_requests", bad_requests.load()},
                      {"bad_messages", bad_messages.load()},
                      {"audio_paced", audio_paced.load()},
                      {"handler_failures", handler_failures.load()},
                      {"operator", op}};
  nlohmann::json refused = nlohmann::json::object();
  for (std::size_t r = 0; r < static_cast<std::size_t>(Refusal::kCount); ++r)
    if (const auto n = refusals.count(static_cast<Refusal>(r)); n > 0)
      refused[std::string(to_string(static_cast<Refusal>(r)))] = n;
  j["refusals"] = refused;
  return j.dump();
}

std::vector<std::string> Server::Impl::edge_origins() const {
  std::vector<std::string> out;
  if (!options.edges) return out;
  for (const EdgeInfo& e : options.edges->live()) out.push_back(e.url);
  return out;
}

}  // namespace dancecraft::server
