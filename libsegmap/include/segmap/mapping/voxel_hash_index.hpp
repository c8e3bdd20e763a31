#pragma once
// Open-addressing hash table from voxel grid keys to voxel slots: linear probing with
// backward-shift deletion (no tombstones), load factor at most 1/2, faster than
// std::unordered_map for the neighbour queries of region growing (mostly misses).

#include <cstdint>
#include <vector>

namespace segmap::mapping {

class VoxelHashIndex {
 public:
  static constexpr std::uint32_t kMissing = 0xFFFFFFFFu;

  /// `initial_slots` (a power of two) avoids rehashing while the map fills up.
  explicit VoxelHashIndex(std::size_t initial_slots = 1u << 12) : initial_(initial_slots) { reset(initial_); }

  std::uint32_t find(std::int32_t x, std::int32_t y, std::int32_t z) const {
    const std::uint64_t k = pack(x, y, z);
    for (std::size_t i = home(x, y, z);; i = (i + 1) & mask_) {
      const Slot& s = slots_[i];
      if (s.key == k) return s.value;
      if (s.key == kEmpty) return kMissing;
    }
  }

  /// The value stored for the key, or `value` newly stored; `inserted` tells which.
  std::uint32_t find_or_insert(std::int32_t x, std::int32_t y, std::int32_t z, std::uint32_t value, bool& inserted) {
    if (2 * (size_ + 1) > slots_.size()) grow();
    const std::uint64_t k = pack(x, y, z);
    for (std::size_t i = home(x, y, z);; i = (i + 1) & mask_) {
      Slot& s = slots_[i];
      if (s.key == k) {
        inserted = false;
        return s.value;
      }
      if (s.key == kEmpty) {
        s = {k, value};
        ++size_;
        inserted = true;
        return value;
      }
    }
  }

  void erase(std::int32_t x, std::int32_t y, std::int32_t z) {
    const std::uint64_t k = pack(x, y, z);
    std::size_t i = home(x, y, z);
    for (;; i = (i + 1) & mask_) {
      if (slots_[i].key == k) break;
      if (slots_[i].key == kEmpty) return;
    }
    // Backward shift: move later entries of the probe run into the hole when their home
    // slot does not lie (cyclically) in (hole, their position].
    std::size_t hole = i;
    for (std::size_t j = (i + 1) & mask_;; j = (j + 1) & mask_) {
      if (slots_[j].key == kEmpty) break;
      const std::size_t h = home_of_packed(slots_[j].key);
      const bool stays = hole <= j ? (hole < h && h <= j) : (hole < h || h <= j);
      if (!stays) {
        slots_[hole] = slots_[j];
        hole = j;
      }
    }
    slots_[hole].key = kEmpty;
    --size_;
  }

  void clear() { reset(initial_); }
  std::size_t size() const { return size_; }
  std::size_t capacity() const { return slots_.size(); }

 private:
  static constexpr std::uint64_t kEmpty = ~0ull;
  static constexpr std::int64_t kOff = 1 << 20;
  struct Slot {
    std::uint64_t key;
    std::uint32_t value;
  };

  static std::uint64_t pack(std::int32_t x, std::int32_t y, std::int32_t z) {
    return (static_cast<std::uint64_t>(x + kOff) << 42) | (static_cast<std::uint64_t>(y + kOff) << 21) |
           static_cast<std::uint64_t>(z + kOff);
  }
  std::size_t home(std::int32_t x, std::int32_t y, std::int32_t z) const {
    // The 2x2x2 voxels of a block get consecutive home slots (one cache line of 8 slots of
    // 16 bytes is half of it): some locality for neighbour queries without long probe runs.
    std::uint64_t h = pack(x >> 1, y >> 1, z >> 1);
    h ^= h >> 31;
    h *= 0x7fb5d329728ea185ULL;
    h ^= h >> 27;
    h *= 0x81dadef4bc2dd44dULL;
    h ^= h >> 33;
    const std::size_t local = static_cast<std::size_t>((x & 1) | ((y & 1) << 1) | ((z & 1) << 2));
    return (static_cast<std::size_t>(h << 3) | local) & mask_;
  }
  std::size_t home_of_packed(std::uint64_t k) const {
    const auto x = static_cast<std::int32_t>(static_cast<std::int64_t>(k >> 42) - kOff);
    const auto y = static_cast<std::int32_t>(static_cast<std::int64_t>((k >> 21) & 0x1FFFFF) - kOff);
    const auto z = static_cast<std::int32_t>(static_cast<std::int64_t>(k & 0x1FFFFF) - kOff);
    return home(x, y, z);
  }
  void reset(std::size_t n) {
    slots_.assign(n, Slot{kEmpty, 0});
    mask_ = n - 1;
    size_ = 0;
  }
  void grow() {
    std::vector<Slot> old;
    old.swap(slots_);
    reset(old.size() * 2);
    for (const Slot& s : old) {
      if (s.key == kEmpty) continue;
      for (std::size_t i = home_of_packed(s.key);; i = (i + 1) & mask_)
        if (slots_[i].key == kEmpty) {
          slots_[i] = s;
          ++size_;
          break;
        }
    }
  }

  std::size_t initial_;
  std::vector<Slot> slots_;
  std::size_t mask_ = 0;
  std::size_t size_ = 0;
};

}  // namespace segmap::mapping
