// One user seed, independent random streams per noise source: the seed's two
// 32-bit halves and a stream number through std::seed_seq (which keeps only
// 32 bits of each entry), so e.g. changing the contact sensor's rate does not
// change the mocap noise.
#pragma once

#include <cstdint>
#include <random>

namespace softarm::plant {

enum : uint32_t { kMocapStream = 1, kContactSensorStream = 2 };

inline void seedEngine(std::mt19937_64& engine, uint64_t seed, uint32_t stream) {
  std::seed_seq sequence{static_cast<uint32_t>(seed & 0xffffffffu),
                         static_cast<uint32_t>(seed >> 32), stream};
  engine.seed(sequence);
}

}  // namespace softarm::plant
