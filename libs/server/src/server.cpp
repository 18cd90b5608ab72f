// The server's public face: construction, start and stop, the edge's deliver(), counters.
// The parts it is made of meet in server_state.hpp.
#include "dancecraft/server/server.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <cstring>
#include <iostream>

#include "dancecraft/core/error.hpp"
#include "server_state.hpp"

namespace dancecraft::server {

namespace {

// Frames from NATS waiting for the network thread, past which an edge sheds them (counted):
// a conductor (or a stranger) faster than the edge can hand out must not grow its memory.
constexpr std::uint64_t kMaxQueuedDeliveries = 4096;
// Descriptors kept for files, NATS, the analyzers' models and the log, beyond connections.
constexpr std::size_t kReservedDescriptors = 64;

// Raises the soft descriptor limit to the hard one and returns it: the connection cap must
// fit under it, or accept() fails with EMFILE long before the cap is reached.
std::size_t raise_descriptor_limit() {
  rlimit r{};
  if (getrlimit(RLIMIT_NOFILE, &r) != 0) return 1024;
  if (r.rlim_cur < r.rlim_max) {
    rlimit want = r;
    want.rlim_cur = r.rlim_max;
    if (setrlimit(RLIMIT_NOFILE, &want) == 0) r = want;
  }
  return r.rlim_cur == RLIM_INFINITY ? std::size_t{1} << 20 : static_cast<std::size_t>(r.rlim_cur);
}

}  // namespace

// What every constructor does once the options are in: caps, access rules, TLS, the socket.
static void prepare(Server::Impl& impl) {
  const ServerOptions& o = impl.options;
  const std::size_t fds = raise_descriptor_limit();
  impl.connection_cap = std::min(
      o.max_connections, fds > kReservedDescriptors * 2 ? fds - kReservedDescriptors : fds / 2);
  impl.addresses.set_caps(AddressCaps{std::min(o.max_connections_per_address, impl.connection_cap),
                                      o.max_pending_per_address, o.max_fetches_per_address,
                                      o.max_sessions_per_minute_per_address});
  AccessOptions a;
  a.operator_token = o.operator_token;
  a.local_operator = o.local_operator;
  a.hosts = o.allowed_hosts;
  a.origins = o.allowed_origins;
  impl.access = std::make_unique<Access>(std::move(a), o.address, o.port);
  if (o.tls_cert.empty() != o.tls_key.empty())
    fail("server", "TLS needs both a certificate and its key");
  if (!o.tls_cert.empty()) {
    impl.tls.emplace(asio::ssl::context::tls_server);
    impl.tls->set_options(asio::ssl::context::default_workarounds | asio::ssl::context::no_sslv2 |
                          asio::ssl::context::no_sslv3 | asio::ssl::context::no_tlsv1 |
                          asio::ssl::context::no_tlsv1_1);
    try {
      impl.tls->use_certificate_chain_file(o.tls_cert.string());
    } catch (const boost::system::system_error& e) {
      fail(o.tls_cert.string(),
           std::string("cannot use this TLS certificate: ") + e.code().message());
    }
    try {
      impl.tls->use_private_key_file(o.tls_key.string(), asio::ssl::context::pem);
    } catch (const boost::system::system_error& e) {
      fail(o.tls_key.string(), std::string("cannot use this TLS key: ") + e.code().message());
    }
  }
  impl.listen();
}

// Viewers and audio sources hold their session: clearing the sets breaks those cycles.
Server::Impl::~Impl() {
  for (auto& [name, s] : sessions) {
    s->viewers.clear();
    s->audio_sources.clear();
  }
}

Server::Server(ServerOptions options, Stage& stage, LoopedAudio looped, StageFactory factory)
    : impl_(std::make_unique<Impl>()) {
  impl_->options = std::move(options);
  impl_->looped = std::move(looped);
  impl_->factory = std::move(factory);
  impl_->main_session = std::make_shared<SessionState>();
  impl_->main_session->name = "main";
  impl_->main_session->stage = &stage;
  stage.set_inline_analysis(false);
  impl_->sessions.emplace("main", impl_->main_session);
  if (!impl_->looped.mono.empty() && !(impl_->looped.rate >= 8000 && impl_->looped.rate <= 192000))
    fail("server", "looped audio needs a rate in 8000..192000 Hz");
  impl_->main_session->input_rate = stage.status().input_rate;
  prepare(*impl_);
}

Server::Server(ServerOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->options = std::move(options);
  impl_->edge = true;
  impl_->main_session = std::make_shared<SessionState>();
  impl_->main_session->name = "main";
  impl_->sessions.emplace("main", impl_->main_session);
  prepare(*impl_);
}

void Server::deliver(std::string_view session, std::span<const std::byte> frame) {
  Impl* impl = impl_.get();
  if (!impl->running || !valid_session_name(session) || frame.size() != kPoseFrameBytes) {
    ++impl->foreign_messages;
    return;
  }
  PoseFrame f;
  try {
    f = decode_pose_frame(frame, "gathering frame");
  } catch (const Error&) {
    ++impl->foreign_messages;
    return;
  }
  auto bytes = std::make_shared<std::array<std::byte, kPoseFrameBytes>>();
  std::memcpy(bytes->data(), frame.data(), kPoseFrameBytes);
  if (impl->deliveries_queued >= kMaxQueuedDeliveries) {
    ++impl->frames_shed;
    return;
  }
  ++impl->frames_delivered;
  ++impl->deliveries_queued;
  asio::post(impl->ioc, [impl, name = std::string(session), f, frame = Frame(std::move(bytes))] {
    --impl->deliveries_queued;
    SessionPtr s;
    {
      std::lock_guard lock(impl->sessions_mutex);
      const auto it = impl->sessions.find(name);
      if (it != impl->sessions.end()) {
        s = it->second;
      } else {
        // Kept even while nobody here watches, so a viewer failing over from another edge
        // finds its recent frames; past the cap the gathering's frames are dropped.
        if (impl->sessions.size() > impl->options.max_sessions) {
          ++impl->frames_unkept;
          return;
        }
        s = std::make_shared<SessionState>();
        s->name = name;
        impl->sessions.emplace(name, s);
        impl->session_count = impl->sessions.size();
      }
    }
    s->last = f;
    ++s->delivered;
    s->idle = false;  // frames still come: the sweep keeps it
    s->remember(f.sequence, frame, impl->options.recent_frames);
    for (const auto& v : s->viewers) v->send(frame);
  });
}

Server::~Server() { stop(); }

void Server::start() {
  if (impl_->running.exchange(true)) return;
  impl_->accept();
  impl_->blocking.emplace(2);
  impl_->network = std::thread([impl = impl_.get()] { impl->run_network(); });
  impl_->clock = std::thread([impl = impl_.get()] { impl->run_clock(); });
  const unsigned workers = std::clamp(impl_->options.analysis_threads, 1u, 16u);
  for (unsigned i = 0; i < workers; ++i)
    impl_->analysts.emplace_back([impl = impl_.get()] { impl->run_analyst(); });
}

void Server::stop() {
  if (!impl_->running.exchange(false)) return;
  impl_->clock.join();
  {
    const std::lock_guard lock(impl_->jobs_mutex);
    impl_->jobs_ready.notify_all();
  }
  for (auto& t : impl_->analysts) t.join();
  impl_->analysts.clear();
  impl_->jobs.clear();
  // Fetches end by their own timeouts and exports by their own end; their answers post to
  // the io_context, still alive.
  while (impl_->fetching > 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (impl_->blocking) impl_->blocking->join();
  asio::post(impl_->ioc, [impl = impl_.get()] {
    beast::error_code ec;
    impl->acceptor.close(ec);
    impl->accept_pause.cancel();
    std::vector<SessionPtr> all;
    {
      std::lock_guard lock(impl->sessions_mutex);
      for (const auto& [name, s] : impl->sessions) all.push_back(s);
    }
    for (const auto& session : all) {
      const std::vector<std::shared_ptr<ViewerLink>> v(session->viewers.begin(),
                                                       session->viewers.end());
      for (const auto& s : v) s->close();
      const std::vector<std::shared_ptr<AudioLink>> a(session->audio_sources.begin(),
                                                      session->audio_sources.end());
      for (const auto& s : a) s->close();
    }
    impl->ioc.stop();  // what is still pending is destroyed with the io_context
  });
  impl_->network.join();
}

unsigned short Server::port() const { return impl_->acceptor.local_endpoint().port(); }
bool Server::tls() const { return impl_->tls.has_value(); }
const std::string& Server::operator_token() const { return impl_->access->token(); }

ServerCounters Server::counters() const {
  ServerCounters c;
  c.viewers = impl_->viewer_count;
  c.audio_sources = impl_->audio_count;
  c.connections = impl_->connections;
  c.sessions = impl_->session_count;
  c.frames_delivered = impl_->frames_delivered;
  c.foreign_messages = impl_->foreign_messages;
  c.frames_replayed = impl_->frames_replayed;
  c.frames_unkept = impl_->frames_unkept;
  c.frames_sent = impl_->frames_sent;
  c.frames_dropped = impl_->frames_dropped;
  c.bad_requests = impl_->bad_requests;
  c.bad_messages = impl_->bad_messages;
  c.refusals = impl_->refusals.total();
  c.audio_paced = impl_->audio_paced;
  c.handler_failures = impl_->handler_failures;
  c.accept_errors = impl_->accept_errors;
  c.connection_cap = impl_->connection_cap;
  c.frames_shed = impl_->frames_shed;
  return c;
}

}  // namespace dancecraft::server
