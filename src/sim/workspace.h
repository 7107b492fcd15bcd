// Internal: the step's scratch memory and the per-sub-step view of the tools.
//
// Every per-cell buffer is cells() long (dense, x-fastest) and is valid wherever the stage
// that reads it looks: stages visit only the active blocks (occupied blocks grown by one),
// and tool-dependent buffers are cleared over the boxes they were last written in. The
// buffers are LazyArrays: their memory pages become resident only where a pass writes, so
// scratch costs memory in proportion to the blocks that have ever been awake, not the grid.
#pragma once
#include <sys/mman.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <new>
#include <type_traits>
#include <vector>
#include <glm/vec3.hpp>

#include "core/region.h"
#include "core/stencil.h"
#include "vclay/params.h"
#include "vclay/state.h"
#include "vclay/tool.h"

namespace vclay {

inline constexpr float kInf = std::numeric_limits<float>::infinity();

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

// Layer 1's displacement δ (cells) as three float planes; disp[c] reads and writes a vec3.
struct DispField {
  float* x = nullptr;
  float* y = nullptr;
  float* z = nullptr;
  struct Ref {
    float& x;
    float& y;
    float& z;
    Ref& operator=(const glm::vec3& v) { x = v.x; y = v.y; z = v.z; return *this; }
    Ref& operator=(const Ref& o) { x = o.x; y = o.y; z = o.z; return *this; }
    operator glm::vec3() const { return {x, y, z}; }
  };
  Ref operator[](std::size_t c) const { return {x[c], y[c], z[c]}; }
  float axis(std::size_t c, int a) const { return a == 0 ? x[c] : a == 1 ? y[c] : z[c]; }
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

// A tool during one sub-step: its poses at the sub-step's start and end.
struct ToolFrame {
  int index = 0;              // into the scene's tool list
  const Tool* tool = nullptr;
  Pose start, end;
  RigidMotion motion;         // start → end
  bool moving = false;
};

struct SubStep {
  double fraction = 1.0;              // share of the step's rates this sub-step applies
  std::vector<ToolFrame> deform;      // deform tools (grabbing and pressing)
  std::vector<ToolFrame> grabbers;    // grabbing deform tools: the tools of layer 1
  std::vector<ToolFrame> material;    // add, remove, paint
  bool any_grabber_moving = false;
};

// Sub-step `sub` of `count` of step n: the tools active at step n, each from its pose at
// n + sub/count to its pose at n + (sub + 1)/count, sorted into deform tools (and among them
// the grabbing ones) and material tools.
SubStep make_substep(const std::vector<Tool>& tools, int n, int sub, int count);
// The same into `out`, reusing its memory (step() allocates nothing after warm-up).
void make_substep(const std::vector<Tool>& tools, int n, int sub, int count, SubStep& out);

struct Workspace {
  // Which blocks the current pass visits (the awake blocks): those that changed in the last
  // step or so far in this one, grown by one block, plus the blocks around the sub-step's
  // tools and those a pass asked to wake. A block outside the set keeps its clay as it is,
  // and no clay moves between it and an active block (so mass is exact); a pass that held
  // back such a flow marks its block in `spill`, and the neighbours of spilled blocks wake.
  BlockSet active;
  // Which blocks hold any cell with ρ > 0: kept by every pass that writes ρ (commit_block,
  // the material tools) and by edits (Engine::edited).
  BlockSet occupied;
  // The clay changed outside step() where the engine cannot tell: every block holding clay
  // wakes at the next step. `woken`: blocks an edit named (Engine::edited), waking likewise.
  bool stale = true;
  std::vector<std::uint32_t> woken;
  std::vector<std::uint8_t> surrounded;   // active blocks whose 26 neighbour blocks are all active
  // per active block, which of the 27 blocks around it (itself included) are active: bit
  // (dx+1) + 3·(dy+1) + 9·(dz+1)
  std::vector<std::uint32_t> around;
  glm::ivec3 nblocks{0};                  // blocks per axis
  std::vector<std::uint8_t> recent;       // blocks changed in the previous step
  std::vector<std::uint8_t> changed_now;  // blocks changed so far in this step
  std::vector<std::uint8_t> wake;         // blocks woken during this step
  std::vector<std::uint8_t> spill;        // blocks whose cells held back a flow into a sleeping block
  std::vector<CellBox> tool_region;       // this sub-step's tools (start and end poses), grown,
                                          // but not the deform tools that stay where they were
  // A deform tool's placement as its fields see it (shape, grab flag, pose), compared
  // exactly: a tool placed as in the previous sub-step has the same fields there.
  struct Placement {
    Shape shape;
    bool grab = true;
    Pose pose;
    bool operator==(const Placement& o) const;
  };
  std::vector<Placement> placed_before;   // the deform tools of the previous sub-step, end poses
  std::vector<Placement> placed_now;      // the same for this sub-step (set_tool_region)

  // deform-tool fields at the sub-step's end pose (layer 2)
  LazyInfFloats phi;             // smallest signed distance to a deform tool (cells), +inf far away
  std::vector<CellBox> tool_boxes;  // boxes where the moving tools wrote phi (reset next time)
  // Φ of the tools that did not move in the sub-step (a base, pins), kept while they stay:
  // only the moving tools' boxes are recomputed each sub-step
  LazyInfFloats static_phi;
  std::vector<Placement> static_key;    // the tools static_phi holds
  std::vector<CellBox> static_boxes;    // where static_phi (and phi from it) were written

  // layer 1
  LazyArray<std::int32_t> owner_slot;        // 0: no tool cell; else 1 + index into owner_list
  std::vector<std::vector<int>> owner_list;  // grabbing tools (sub-step order) owning the cell
                                             // (entries past the sub-step's last slot are spare memory)
  std::vector<CellBox> owner_boxes;
  std::vector<LazyInfFloats> dist;           // pseudo-distance per grabbing tool (cells), +inf unreached
  std::vector<std::vector<std::uint32_t>> touched;      // blocks where each distance field set cells
  std::vector<std::vector<std::uint8_t>> touched_flag;  // the same as flags per block
  std::vector<ChunkBuckets> buckets;         // each propagation's bucket queue (its ring of buckets)
  struct FarEntry {  // a cell waiting beyond the bucket window
    float d;
    std::uint32_t cell;
    bool operator>(const FarEntry& o) const { return d > o.d || (d == o.d && cell > o.cell); }
  };
  std::vector<std::vector<FarEntry>> far;    // each propagation's heap of far cells
  std::vector<std::vector<float>> dist_between;     // d_ij (cells), floored at 1, +inf unreachable
  // δ per cell (cells), valid on the active blocks from displacement_field to transport. Its
  // x and y planes are `amount` and `amount2`, which no pass reads before writing them again
  // (layer 3 and layer 2 plan before they gather); z has a plane of its own.
  DispField disp;
  LazyArray<float> disp_z;
  // 1 where δ was set this sub-step: `mode`, which transport does not use and layer 3
  // rewrites before reading
  LazyArray<std::uint8_t>& reached() { return mode; }
  LazyArray<std::uint8_t> fed;               // 1 where transport brought in more than it took out

  // shared per-cell scratch of the gather passes
  LazyArray<float> amount;       // what a cell gives this pass (density)
  LazyArray<float> norm;         // its weight normaliser Σw (or limiter)
  LazyArray<float> amount2;      // a second share with its own weights (layer 2's pour; its
                                 // normaliser lives in `limit`, which the pour does not use)
  LazyInfFloats room_dist;       // distance (cells) to the nearest cell with room (layer 2)
  LazyArray<float> limit;        // a source's share of what it is asked for (dilation); the
                                 // pour's second normaliser; the blur's intermediate passes
  LazyArray<std::uint8_t> mode;
  LazyArray<std::uint8_t> draw_mode;  // 1 where a cell draws void (dilation), else 0
  LazyArray<float> blur;         // ρ̃: density blurred by a Gaussian (dilation)
  // Per block, for the blur of this sub-step (blur_epoch): which cells have been checked for
  // a neighbour whose ρ̃ is lower by more than the dilation margin (`checked`), and which
  // have one (`drop`). A cell without one draws nothing in any iteration of the sub-step.
  struct DropMask {
    std::uint64_t checked[8] = {}, drop[8] = {};
    std::uint32_t epoch = 0;
  };
  std::vector<DropMask> drop_mask;
  std::uint32_t blur_epoch = 0;

  // next state of the active blocks, stored block by block: block b of w.active.list has
  // slot[b], and cell c of it is next_density[slot·kBlock³ + local(c)]. Up to kOnePassBlocks
  // active blocks every block has its own slot and gather_commit gathers them all at once;
  // beyond, only two slabs of blocks (one block layer along z each) hold a slot at a time.
  static constexpr std::size_t kOnePassBlocks = 1024;  // 10 MiB of next state with 4 properties
  bool one_pass = false;
  std::vector<std::int32_t> slot;
  std::vector<std::uint32_t> slab_begin;     // where each slab starts in active.list, then its size
  std::vector<std::uint8_t> gathered;        // per block: the last gather wrote its next state
  // the room distance's search: per active block (by its place in active.list, mask_slot[b]),
  // one bit a cell (bit lx + kBlock·ly of word lz)
  static_assert(kBlock == 8, "a CellMask word holds one 8×8 layer of a block");
  using CellMask = std::array<std::uint64_t, kBlock>;
  static constexpr std::uint64_t kMaskCol0 = 0x0101010101010101ull;  // a word's cells with lx = 0
  static constexpr std::uint64_t kMaskCol7 = kMaskCol0 << 7;          // and with lx = 7
  std::vector<std::int32_t> mask_slot;
  std::vector<CellMask> room_enter, room_front, room_next;
  std::vector<std::uint32_t> mask_stamp;
  std::vector<std::uint32_t> room_fronts, room_candidates;  // the search's blocks at a level
  // per block, the pour's givers as the last plan of the block found them (one bit a cell)
  std::vector<CellMask> giver_bits;
  std::vector<CellMask> drawer_bits;  // the same for the dilation's drawers
  std::vector<float> next_density;
  std::vector<std::uint8_t> next_kept;  // 1: the gather left the cell as it is (nothing stored)
  std::vector<std::vector<float>> next_props;
  std::size_t next_index(std::size_t b, int i, int j, int k) const {
    return std::size_t(slot[b]) * kBlockCells + std::size_t(i % kBlock + kBlock * (j % kBlock + kBlock * (k % kBlock)));
  }
  static constexpr std::size_t kBlockCells = std::size_t(kBlock) * kBlock * kBlock;

  // Layer 2's planning passes revisit only the blocks where their result can differ from
  // the last time: a cell's plan depends on its 26-neighbourhood (ρ, which blocks are awake)
  // and on fields fixed during layer 2 (cover, Φ, room distance, ρ̃). So a block that had no
  // work (no donor, no drawer) keeps having none until a block next to it changes or wakes.
  struct PlanSet {
    std::vector<std::uint8_t> dirty;         // blocks changed since this plan last ran
    std::vector<std::uint8_t> awake_before;  // the active flags when it last ran
    std::vector<std::uint8_t> work;          // blocks where it found work
    bool fresh = true;                       // next run visits every active block
  };
  PlanSet pour_plan, draw_plan;
  std::vector<std::uint32_t> visit;          // the blocks the current planning pass visits

  // block flags a pass grows or combines while it works (dilate_blocks' result, plan_visit's
  // and narrow_active's sets): kept so that a step allocates nothing
  std::vector<std::uint8_t> block_scratch, block_scratch2;
  // the blur's block sets (the active blocks grown by 0..3) and its quiet flags per pass
  BlockSet blur_sets[4];
  std::vector<std::uint8_t> blur_quiet[4];
  std::vector<double> blur_kernel;
  // update_tool_fields: the static tools' placements and the moving tools of the sub-step
  std::vector<Placement> static_now;
  std::vector<const ToolFrame*> moving_now;
  // displacement_field: e_i = min over j ≠ i of d_ij
  std::vector<float> nearest_other;

  // the material tools' per-z-slice sums (added in slice order: deterministic)
  std::vector<double> slice_sum;
  std::vector<std::uint8_t> slice_changed;

  // per-block reductions (summed in block order: deterministic)
  std::vector<double> block_sum;
  std::vector<double> block_max;
  std::vector<std::uint8_t> block_changed;

  void prepare(const State& s);
  // Layer 1's buffers exist only once a grabbing tool has moved.
  void prepare_layer1(const State& s);
};

// Size the scratch for `s`, find the blocks holding clay and wake them all (what a stage test
// or a microbenchmark that drives the stages directly starts from).
void wake_all(const State& s, Workspace& w);

// Ready the scratch for a step of `s`: sized to its grid (a new grid drops everything), and
// the blocks that edits woke (stale, woken) marked as changed in the previous step.
void wake_for_step(const State& s, Workspace& w);

// The largest coverage of cell c by any deform tool, clamp(½ − Φ, 0, 1) (coverage falls as
// the distance grows, so the closest tool covers most); layer 2's capacity is 1 − cover.
inline float cover_of(const Workspace& w, std::size_t c) {
  const float d = w.phi[c];
  return d < 0.5f ? float(std::clamp(0.5 - double(d), 0.0, 1.0)) : 0.0f;
}

// Recompute the active block set (see Workspace::active).
void update_active(State& s, Workspace& w);

// Wake the neighbours of the blocks marked in w.spill (and clear it).
void wake_spilled(const GridSpec& g, Workspace& w);

// Rebuild w.active's list and w.surrounded after its flags changed.
void rebuild_active(const GridSpec& g, Workspace& w);

// Choose the blocks a planning pass visits (w.visit) from `ps`, then reset `ps` for the next run.
void plan_visit(const GridSpec& g, Workspace& w, Workspace::PlanSet& ps);

// Whether the block holding cell (i,j,k) is active.
inline bool active_at(const GridSpec& g, const Workspace& w, int i, int j, int k) {
  glm::ivec3 nb = g.blocks();
  return w.active.flag[std::size_t(i / kBlock) + std::size_t(nb.x) * (std::size_t(j / kBlock) + std::size_t(nb.y) * (k / kBlock))];
}

// Copy block b's next_density / next_props into the state and refresh its occupancy and
// change flags; finish_commit then rebuilds the occupied list and returns whether any active
// block changed.
void commit_block(State& s, Workspace& w, std::size_t b);
bool finish_commit(State& s, Workspace& w);

}  // namespace vclay

#include <tbb/parallel_for.h>
namespace vclay {
// Run fn(block, range) for every active block, in parallel. Each call may write only the
// cells of its own block (a gather), so the result does not depend on the thread count.
template <class Fn>
void for_active_blocks(const GridSpec& g, const Workspace& w, Fn&& fn) {
  const auto& list = w.active.list;
  tbb::parallel_for(std::size_t(0), list.size(), [&](std::size_t n) {
    std::size_t b = list[n];
    fn(b, block_range(g, b));
  });
}
// Run fn(block, range) for every block of `list`, in parallel (a gather, as above).
template <class Fn>
void for_blocks(const GridSpec& g, const std::vector<std::uint32_t>& list, Fn&& fn) {
  tbb::parallel_for(std::size_t(0), list.size(), [&](std::size_t n) {
    std::size_t b = list[n];
    fn(b, block_range(g, b));
  });
}
// A gather pass and its commit: fn(b, range) computes the next state of every active block
// (write_cell at next_index; it reads the state only within one cell of the block) and
// returns true, or returns false without writing when no cell of the block can change; then
// the state takes it. Returns whether any cell changed. A few active blocks (w.one_pass) are
// gathered all in one parallel pass, then committed in another. Otherwise it runs slab by
// slab along z, each slab's blocks in parallel, and commits slab z once slab z + 1 (the last
// to read its cells) has been gathered: the same result as gathering everything first, with
// two slabs of next state.
template <class Fn>
bool gather_commit(State& s, Workspace& w, Fn&& fn) {
  const GridSpec& g = s.grid;
  const auto& list = w.active.list;
  if (w.one_pass) {
    tbb::parallel_for(std::size_t(0), list.size(), [&](std::size_t n) {
      const std::size_t b = list[n];
      w.gathered[b] = fn(b, block_range(g, b));
    });
    tbb::parallel_for(std::size_t(0), list.size(), [&](std::size_t n) { commit_block(s, w, list[n]); });
    return finish_commit(s, w);
  }
  const auto& slab = w.slab_begin;
  auto gather = [&](std::size_t z) {
    tbb::parallel_for(std::size_t(slab[z]), std::size_t(slab[z + 1]), [&](std::size_t n) {
      const std::size_t b = list[n];
      w.gathered[b] = fn(b, block_range(g, b));
    });
  };
  auto commit = [&](std::size_t z) {
    tbb::parallel_for(std::size_t(slab[z]), std::size_t(slab[z + 1]), [&](std::size_t n) { commit_block(s, w, list[n]); });
  };
  const std::size_t slabs = slab.size() - 1;
  for (std::size_t z = 0; z < slabs; ++z) {
    gather(z);
    if (z > 0) commit(z - 1);
  }
  if (slabs > 0) commit(slabs - 1);
  return finish_commit(s, w);
}

// fn(q, n) for each of the 26 neighbours n of cell (i,j,k) inside the grid, q its index in
// neighbours26(). Cells away from the grid's faces take a fast path without bounds checks.
template <class Fn>
[[gnu::flatten]] inline void each_neighbour(const GridSpec& g, int i, int j, int k, Fn&& fn) {
  const Neighbour* nb = neighbours26();
  if (i > 0 && j > 0 && k > 0 && i < g.size.x - 1 && j < g.size.y - 1 && k < g.size.z - 1) {
    const long sx = 1, sy = g.size.x, sz = long(g.size.x) * g.size.y;
    const long c = long(g.index(i, j, k));
    for (int q = 0; q < 26; ++q) fn(q, std::size_t(c + nb[q].di * sx + nb[q].dj * sy + nb[q].dk * sz));
    return;
  }
  for (int q = 0; q < 26; ++q) {
    int ni = i + nb[q].di, nj = j + nb[q].dj, nk = k + nb[q].dk;
    if (g.inside(ni, nj, nk)) fn(q, g.index(ni, nj, nk));
  }
}

// Like each_neighbour, for a cell of an active block: fn(q, n) for the neighbours in active
// blocks, blocked(q, n) for those in sleeping blocks.
template <class Fn, class Blocked>
[[gnu::flatten]] inline void each_active_neighbour(const GridSpec& g, const Workspace& w, int i, int j, int k, Fn&& fn, Blocked&& blocked) {
  const int li = i % kBlock, lj = j % kBlock, lk = k % kBlock;
  if (li > 0 && lj > 0 && lk > 0 && li < kBlock - 1 && lj < kBlock - 1 && lk < kBlock - 1) {
    each_neighbour(g, i, j, k, fn);  // all in the cell's own (active) block
    return;
  }
  if (w.surrounded[std::size_t(i / kBlock) + std::size_t(w.nblocks.x) * (std::size_t(j / kBlock) + std::size_t(w.nblocks.y) * (k / kBlock))]) {
    each_neighbour(g, i, j, k, fn);  // every neighbour block is active
    return;
  }
  const Neighbour* nb = neighbours26();
  // a cell on its block's faces: the neighbour's block from the local coordinates
  const std::uint32_t around = w.around[std::size_t(i / kBlock) + std::size_t(w.nblocks.x) * (std::size_t(j / kBlock) + std::size_t(w.nblocks.y) * (k / kBlock))];
  const long c = long(g.index(i, j, k)), sy = g.size.x, sz = long(g.size.x) * g.size.y;
  auto side = [](int l) { return l < 0 ? 0 : l >= kBlock ? 2 : 1; };
  for (int q = 0; q < 26; ++q) {
    const int ni = i + nb[q].di, nj = j + nb[q].dj, nk = k + nb[q].dk;
    if (!g.inside(ni, nj, nk)) continue;
    const std::size_t n = std::size_t(c + nb[q].di + nb[q].dj * sy + nb[q].dk * sz);
    if ((around >> (side(li + nb[q].di) + 3 * side(lj + nb[q].dj) + 9 * side(lk + nb[q].dk))) & 1u) fn(q, n);
    else blocked(q, n);
  }
}

// The cells of block range r that are flagged or have a flagged cell among their 26
// neighbours: mask[local] = 1, local = (i − lo.x) + kBlock·((j − lo.y) + kBlock·(k − lo.z)).
// A gather skips the other cells: no giver around them, nothing flows in or out. Returns
// whether any cell is marked. flagged(c) may also be true of cells that give nothing (it only
// narrows the work).
using BlockMask = std::uint8_t[kBlock * kBlock * kBlock];
template <class Flagged>
inline bool near_flagged(const GridSpec& g, const BlockRange& r, Flagged&& flagged, BlockMask& mask) {
  std::memset(mask, 0, sizeof(BlockMask));
  bool any = false;
  const int klo = std::max(r.lo.z - 1, 0), khi = std::min(r.hi.z + 1, g.size.z);
  const int jlo = std::max(r.lo.y - 1, 0), jhi = std::min(r.hi.y + 1, g.size.y);
  const int ilo = std::max(r.lo.x - 1, 0), ihi = std::min(r.hi.x + 1, g.size.x);
  for (int k = klo; k < khi; ++k)
    for (int j = jlo; j < jhi; ++j) {
      const std::size_t row = g.index(0, j, k);
      for (int i = ilo; i < ihi; ++i) {
        if (!flagged(row + std::size_t(i))) continue;
        any = true;
        const int k0 = std::max(k - 1, r.lo.z), k1 = std::min(k + 1, r.hi.z - 1);
        const int j0 = std::max(j - 1, r.lo.y), j1 = std::min(j + 1, r.hi.y - 1);
        const int i0 = std::max(i - 1, r.lo.x), i1 = std::min(i + 1, r.hi.x - 1);
        for (int z = k0; z <= k1; ++z)
          for (int y = j0; y <= j1; ++y)
            for (int x = i0; x <= i1; ++x) mask[(x - r.lo.x) + kBlock * ((y - r.lo.y) + kBlock * (z - r.lo.z))] = 1;
      }
    }
  return any;
}
// Cell (i,j,k) of block range r in a Workspace::CellMask: set it, read it.
inline void set_cell_bit(Workspace::CellMask& m, const BlockRange& r, int i, int j, int k) {
  m[std::size_t(k - r.lo.z)] |= std::uint64_t(1) << ((i - r.lo.x) + kBlock * (j - r.lo.y));
}
inline bool cell_bit(const Workspace::CellMask& m, const BlockRange& r, int i, int j, int k) {
  return ((m[std::size_t(k - r.lo.z)] >> ((i - r.lo.x) + kBlock * (j - r.lo.y))) & 1u) != 0;
}
inline int mask_index(const BlockRange& r, int i, int j, int k) {
  return (i - r.lo.x) + kBlock * ((j - r.lo.y) + kBlock * (k - r.lo.z));
}

// Write the gathered content of cell c: kept + Σ inflows with their properties. A cell with
// no flow in or out is only marked kept: copying it would move its five values through the
// cache twice (the commit leaves it alone instead).
// x: the cell's place in the next state (Workspace::next_index).
inline void write_cell(State& s, Workspace& w, std::size_t c, std::size_t x, double out, double in,
                       const std::vector<double>& nu) {
  const int P = s.components();
  if (in == 0.0 && out == 0.0) {  // unchanged: the commit leaves the cell as it is
    w.next_kept[x] = 1;
    return;
  }
  w.next_kept[x] = 0;
  double kept = double(s.density[c]) - out;
  double nr = kept + in;
  w.next_density[x] = float(std::max(nr, 0.0));
  for (int v = 0; v < P; ++v)
    w.next_props[v][x] = nr > 0.0 ? float((kept * s.props[v][c] + nu[v]) / nr) : s.props[v][c];
}

// A per-thread scratch of n zeros (slot 0 or 1 for two at once): the gathers' property sums,
// eq. 6's weights. A thread's first use, or a larger n, allocates; later steps do not.
inline std::vector<double>& thread_scratch(std::size_t n, int slot = 0) {
  thread_local std::vector<double> v[2];
  v[slot].assign(n, 0.0);
  return v[slot];
}

// Sum of w.block_sum over the active blocks, in block order.
double sum_active(const Workspace& w);
double max_active(const Workspace& w);
}  // namespace vclay
