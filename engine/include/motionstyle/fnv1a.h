// FNV-1a, 64 bits: the one content hash of the project (model checksums, validation splits,
// style ids). Stable across platforms and runs; not a defence against a chosen collision.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace motionstyle {

class Fnv1a {
 public:
  static constexpr std::uint64_t kOffsetBasis = 0xcbf29ce484222325ull;
  // The basis model files' checksums and training splits have always used: FNV's offset
  // basis a digit short (1469598103934665603). Kept so that every written file still checks
  // and every split stays the same; it hashes as well.
  static constexpr std::uint64_t kFileBasis = 1469598103934665603ull;

  explicit Fnv1a(std::uint64_t basis = kOffsetBasis) : hash_(basis) {}

  // The bytes as they are (no length).
  void AddBytes(std::string_view bytes) {
    for (unsigned char c : bytes) {
      hash_ ^= c;
      hash_ *= 0x100000001b3ull;
    }
  }
  // Eight little-endian bytes.
  void Add(std::uint64_t value) {
    for (int i = 0; i < 8; ++i) {
      hash_ ^= (value >> (8 * i)) & 0xff;
      hash_ *= 0x100000001b3ull;
    }
  }
  // The length, then the bytes: strings one after another cannot run into each other.
  void Add(std::string_view text) {
    Add(static_cast<std::uint64_t>(text.size()));
    AddBytes(text);
  }
  // Rounded to 1e-6, so that values that went through text and back hash alike.
  void AddQuantised(double v) { Add(static_cast<std::uint64_t>(std::llround(v * 1e6))); }
  std::uint64_t value() const { return hash_; }

 private:
  std::uint64_t hash_;
};

}  // namespace motionstyle
