// Fuzz target: the VISCA reply parser and the VISCA-over-IP framing (examples/drivers/visca.hpp).
// Invariants: the stream parser's replies are exactly the frames classify_frame() accepts (a
// brute-force re-split of the stream), each at most 16 bytes and ending in FF; every byte is
// either in a reply or counted as skipped; the parser never holds more than one frame; an
// accepted IP header's length matches the datagram; counts <-> radians round-trip in range.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "drivers/visca.hpp"
#include "fuzz/fuzz_input.hpp"

namespace visca = pfollow::drivers::visca;

namespace {

// The reference split: the same rules as ReplyParser, written as a scan over the whole buffer.
std::vector<visca::Message> reference_frames(const std::uint8_t* d, std::size_t n) {
  std::vector<visca::Message> out;
  std::size_t i = 0;
  while (i < n) {
    if ((d[i] & 0x80) == 0 || d[i] == visca::kTerminator) {
      ++i;
      continue;
    }
    std::size_t j = i + 1;  // the frame runs to the first FF or the next start byte
    while (j < n && d[j] != visca::kTerminator && (d[j] & 0x80) == 0) ++j;
    if (j < n && d[j] == visca::kTerminator && j - i + 1 <= visca::kMaxMessageBytes) {
      visca::Message m;
      for (std::size_t k = i; k <= j; ++k) m.push(d[k]);
      visca::Reply r;
      if (visca::classify_frame(m, r)) out.push_back(m);
      i = j + 1;
    } else if (j < n && d[j] != visca::kTerminator) {
      i = j;  // a start byte inside the frame begins a new one
    } else if (j - i + 1 > visca::kMaxMessageBytes) {
      // Over-long: discarded up to the next FF, or up to a start byte after the first 15 bytes.
      std::size_t k = i + visca::kMaxMessageBytes - 1;
      while (k < n && d[k] != visca::kTerminator && (d[k] & 0x80) == 0) ++k;
      i = (k < n && d[k] == visca::kTerminator) ? k + 1 : k;
    } else {
      break;  // unfinished frame at the end
    }
  }
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using pfollow::fuzz::require;
  visca::ReplyParser parser;
  std::vector<visca::Message> got;
  std::uint64_t reply_bytes = 0;
  for (std::size_t i = 0; i < size; ++i) {
    visca::Reply r;
    if (parser.push(data[i], r)) {
      require(r.raw.size >= 3 && r.raw.size <= visca::kMaxMessageBytes, "reply of 3-16 bytes");
      require(r.raw[r.raw.size - 1] == visca::kTerminator, "reply ends in FF");
      require(r.payload_size() + 3u == r.raw.size, "payload size");
      if (r.kind == visca::ReplyKind::Error) require(r.error_code != 0, "an error has its code");
      got.push_back(r.raw);
      reply_bytes += r.raw.size;
    }
    require(!parser.in_frame() || parser.partial().size < visca::kMaxMessageBytes,
            "at most one frame held");
  }
  const std::uint64_t held = parser.in_frame() ? parser.partial().size : 0;
  require(reply_bytes + parser.skipped_bytes() + held == size, "every byte accounted for");
  const auto want = reference_frames(data, size);
  require(got.size() == want.size(), "replies match the reference split");
  for (std::size_t k = 0; k < got.size(); ++k)
    require(got[k].size == want[k].size &&
                std::equal(got[k].data(), got[k].data() + got[k].size, want[k].data()),
            "reply bytes match the reference split");

  visca::IpHeader h;
  if (visca::decode_ip(data, size, h)) {
    require(h.payload_length + visca::kIpHeaderBytes == size, "IP length matches");
    if (size - visca::kIpHeaderBytes <= visca::kMaxMessageBytes) {
      const auto d = visca::encode_ip(static_cast<visca::PayloadType>(h.payload_type), h.sequence,
                                      data + visca::kIpHeaderBytes, size - visca::kIpHeaderBytes);
      require(d.size == size && std::equal(data, data + size, d.data()), "IP re-encodes");
    }
  }

  pfollow::fuzz::FuzzInput in(data, size);
  const double pan = in.real(), tilt = in.real();
  for (const auto mode : {visca::PositionMode::EviD100, visca::PositionMode::D30Compatible}) {
    const visca::PositionScale s = visca::position_scale(mode);
    const long pc = visca::pan_rad_to_counts(pan, s), tc = visca::tilt_rad_to_counts(tilt, s);
    require(std::abs(pc) <= s.pan_max_counts && std::abs(tc) <= s.tilt_max_counts,
            "counts within the unit's limits");
    const double back = visca::pan_counts_to_rad(pc, s);
    require(std::isfinite(back), "radians finite");
    if (std::isfinite(pan) &&
        std::abs(pan) * visca::kDegPerRad * s.pan_counts_per_deg < s.pan_max_counts)
      require(std::abs(back - pan) <= 0.5 / (s.pan_counts_per_deg * visca::kDegPerRad) + 1e-12,
              "pan round-trips within half a count");
  }
  return 0;
}
