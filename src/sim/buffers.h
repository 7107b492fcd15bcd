// Internal: the containers the engine's scratch is made of — block sets, grid-sized lazily
// resident planes, the bucket queue's chunk pool, the displacement field.
#pragma once
#include <sys/mman.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <new>
#include <type_traits>
#include <vector>
#include <glm/vec3.hpp>

#include "core/region.h"

namespace vclay {

// A set of blocks, kept as a flag per block plus a sorted list (the order stages visit them in).
struct BlockSet {
  std::vector<std::uint8_t> flag;  // block_count entries, 1 = in the set
  std::vector<std::uint32_t> list; // indices of flagged blocks, ascending
  void rebuild_list() {
    list.clear();
    each_flagged(flag, [&](std::size_t b) { list.push_back(std::uint32_t(b)); });
  }
};


// n zero-filled elements in anonymous memory (mmap): a page becomes resident only when it is
// first written, so the parts of a grid-sized buffer that no pass touches cost nothing.
template <class T>
class LazyArray {
  static_assert(std::is_trivially_copyable_v<T>);

 public:
  LazyArray() = default;
  ~LazyArray() { release(); }
  LazyArray(const LazyArray&) = delete;
  LazyArray& operator=(const LazyArray&) = delete;
  LazyArray(LazyArray&& o) noexcept : p_(o.p_), n_(o.n_) { o.p_ = nullptr; o.n_ = 0; }
  LazyArray& operator=(LazyArray&& o) noexcept {
    if (this != &o) { release(); p_ = o.p_; n_ = o.n_; o.p_ = nullptr; o.n_ = 0; }
    return *this;
  }
  // n zeros (the previous content is dropped); n = 0 frees the memory
  void reset(std::size_t n) {
    release();
    if (n == 0) return;
    void* m = mmap(nullptr, n * sizeof(T), PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (m == MAP_FAILED) throw std::bad_alloc();
    p_ = static_cast<T*>(m);
    n_ = n;
  }
  std::size_t size() const { return n_; }
  bool empty() const { return n_ == 0; }
  T* data() { return p_; }
  const T* data() const { return p_; }
  T& operator[](std::size_t i) { return p_[i]; }
  const T& operator[](std::size_t i) const { return p_[i]; }

 private:
  void release() {
    if (p_) munmap(p_, n_ * sizeof(T));
    p_ = nullptr;
    n_ = 0;
  }
  T* p_ = nullptr;
  std::size_t n_ = 0;
};

// A LazyArray of floats that reads +inf where nothing was written: stored as the bits of the
// value XOR those of +inf, so the zero pages read as +inf. Values round-trip exactly.
class LazyInfFloats {
 public:
  static constexpr std::uint32_t kInfBits = 0x7f800000u;
  void reset(std::size_t n) { raw_.reset(n); }
  std::size_t size() const { return raw_.size(); }
  float operator[](std::size_t i) const { return std::bit_cast<float>(raw_[i] ^ kInfBits); }
  void set(std::size_t i, float v) { raw_[i] = std::bit_cast<std::uint32_t>(v) ^ kInfBits; }
  // a plain copy (tests compare fields)
  operator std::vector<float>() const {
    std::vector<float> out(size());
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = (*this)[i];
    return out;
  }

 private:
  LazyArray<std::uint32_t> raw_;
};

// Layer 1's displacement δ (cells) as three float planes of its own; disp[c] reads and writes a vec3.
struct DispField {
  LazyArray<float> x, y, z;
  void reset(std::size_t n) { x.reset(n); y.reset(n); z.reset(n); }
  struct Ref {
    float& x;
    float& y;
    float& z;
    Ref& operator=(const glm::vec3& v) { x = v.x; y = v.y; z = v.z; return *this; }
    Ref& operator=(const Ref& o) { x = o.x; y = o.y; z = o.z; return *this; }
    operator glm::vec3() const { return {x, y, z}; }
  };
  Ref operator[](std::size_t c) { return {x[c], y[c], z[c]}; }
  glm::vec3 operator[](std::size_t c) const { return {x[c], y[c], z[c]}; }
  const float* plane(int a) const { return a == 0 ? x.data() : a == 1 ? y.data() : z.data(); }
};

// The buckets of a bucket queue as lists of fixed-size chunks drawn from one pool, whose
// memory is kept between uses: once it has grown to the largest queue, pushing allocates
// nothing. A bucket yields its cells in the order they were pushed.
class ChunkBuckets {
 public:
  static constexpr std::uint32_t kChunk = 256;  // cells per chunk
  // `buckets` empty buckets (every chunk back in the pool).
  void reset(std::size_t buckets) {
    for (Slot& sl : slots_) release(sl);
    slots_.resize(buckets);
  }
  std::uint32_t size(std::size_t b) const { return slots_[b].count; }
  void push(std::size_t b, std::uint32_t v) {
    Slot& sl = slots_[b];
    if (sl.count % kChunk == 0) {  // the tail is full (or there is none): a new chunk
      const std::int32_t c = take();
      if (sl.tail < 0) sl.head = c;
      else next_[std::size_t(sl.tail)] = c;
      sl.tail = c;
    }
    cells_[std::size_t(sl.tail) * kChunk + sl.count % kChunk] = v;
    ++sl.count;
  }
  // fn(v) for each cell of bucket b in push order, then the bucket is empty. fn may push into
  // other buckets, never into b.
  template <class Fn>
  void drain(std::size_t b, Fn&& fn) {
    const std::uint32_t n = slots_[b].count;
    std::int32_t c = slots_[b].head;
    for (std::uint32_t i = 0; i < n; ++i) {
      if (i > 0 && i % kChunk == 0) c = next_[std::size_t(c)];
      fn(cells_[std::size_t(c) * kChunk + i % kChunk]);  // re-read: a push may have grown the pool
    }
    release(slots_[b]);
  }

 private:
  struct Slot {
    std::int32_t head = -1, tail = -1;
    std::uint32_t count = 0;
  };
  std::int32_t take() {
    if (free_ < 0) {  // grow the pool (only until it holds the largest queue)
      const std::size_t chunks = next_.size();
      next_.resize(chunks + std::max<std::size_t>(16, chunks / 2), -1);
      cells_.resize(next_.size() * kChunk);
      for (std::size_t c = next_.size(); c-- > chunks;) {
        next_[c] = free_;
        free_ = std::int32_t(c);
      }
    }
    const std::int32_t c = free_;
    free_ = next_[std::size_t(c)];
    next_[std::size_t(c)] = -1;
    return c;
  }
  void release(Slot& sl) {
    if (sl.head >= 0) {
      next_[std::size_t(sl.tail)] = free_;
      free_ = sl.head;
    }
    sl = Slot{};
  }
  std::vector<Slot> slots_;
  std::vector<std::uint32_t> cells_;  // chunk c holds cells_[c·kChunk, (c + 1)·kChunk)
  std::vector<std::int32_t> next_;    // the next chunk of the same bucket (or of the pool), -1
  std::int32_t free_ = -1;            // the pool of free chunks
};

}  // namespace vclay
