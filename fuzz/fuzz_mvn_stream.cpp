// libFuzzer target: the MVN stream decoder. The input is a sequence of datagrams, each preceded
// by its length (two bytes), as a socket would hand them over; the decoder must take any of
// them without crashing, and every frame it publishes must be sound (finite, unit quaternions:
// motion_checks.hpp), its statistics consistent.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "motion_checks.hpp"
#include "retarget/io/mvn_stream.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
  retarget::MvnStreamOptions options;
  options.maxCharacters = 2;
  retarget::MvnStreamDecoder decoder(options);
  std::size_t at = 0;
  while (at + 2 <= size) {
    const std::size_t n =
        std::min<std::size_t>(std::size_t(bytes[at]) << 8 | bytes[at + 1], size - at - 2);
    at += 2;
    if (decoder.feed(bytes + at, n) == retarget::MvnFeed::Frame)
      retarget::fuzz::requireSound(decoder.frame(decoder.lastCharacter()),
                                   retarget::kMvnBodySegments);
    at += n;
  }
  for (int c = 0; c < decoder.characterCount(); ++c) {
    const int id = decoder.characterId(c);
    if (decoder.flush(id))
      retarget::fuzz::requireSound(decoder.frame(id), retarget::kMvnBodySegments);
    const retarget::MvnStreamStatistics& s = decoder.statistics(id);
    if (s.samples < 0 || s.lost < 0 || s.late < 0 || s.incomplete > s.samples) std::abort();
  }
  return 0;
}
