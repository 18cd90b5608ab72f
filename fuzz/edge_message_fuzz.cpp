// libFuzzer target for what an edge reads from NATS: the first byte picks a subject (as the
// gathering's subscription delivers it), a pose frame, or an edge announcement. Every one is
// refused (counted) or read whole; none may crash, and a subject's session is always a valid
// session name.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <string_view>

#include "../libs/server/src/query.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/server/edge_directory.hpp"
#include "dancecraft/server/nats_link.hpp"
#include "dancecraft/server/pose_frame.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::span<const std::byte> bytes(reinterpret_cast<const std::byte*>(data + 1), size - 1);
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  switch (data[0] % 3) {
    case 0: {
      const std::string s = dancecraft::server::session_of_subject(text);
      if (!s.empty() && !dancecraft::server::valid_session_name(s)) std::abort();
      break;
    }
    case 1:
      try {
        (void)dancecraft::server::decode_pose_frame(bytes, "fuzz");
      } catch (const dancecraft::Error&) {
      }
      break;
    default: {
      static dancecraft::server::EdgeDirectory directory;
      const bool heard = directory.heard(bytes);
      if (heard && directory.live().size() > dancecraft::server::EdgeDirectory::kMaxEdges)
        std::abort();
      break;
    }
  }
  return 0;
}
