#ifndef RFS_SLAM_INTERNAL_ANCESTRY_MAP_H_
#define RFS_SLAM_INTERNAL_ANCESTRY_MAP_H_

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "core/rigid.h"
#include "core/status.h"

namespace rfs::slam::internal {

// DP-SLAM's distributed particle map (Eliazar and Parr, IJCAI 2003; DP-SLAM
// 2.0, ICRA 2004): ONE occupancy grid shared by all particles, and an
// ancestry tree of particles. A cell holds a short list of observation
// entries, each keyed by the ancestry node that made it; an entry holds the
// cell's cumulative statistics (laser stops `hits`, traversed distance) as
// seen along that node's lineage. A particle's view of a cell is the entry of
// its deepest ancestor (itself included) that has one; cells no ancestor
// observed are unknown. The tree is pruned after every step: nodes without
// surviving descendants are removed with their entries, and a node with a
// single child absorbs it, so the tree has fewer than 2P nodes and the map
// holds about one entry per observed cell plus those of the recent,
// still-disputed observations: memory grows with the map and the particles,
// not their product.
//
// Lookups: every step the tree's leaves (the particles) are numbered in
// depth-first order ("ordinals"), so that each node's descendants occupy a
// contiguous range [lo, hi) of ordinals. The entries of a cell then form a
// laminar family of ranges, and the deepest ancestor of ordinal o is the
// innermost range containing it. For the cells around the robot (a square
// window moved every step), the first lookup of a step turns the cell's
// entries into sorted ordinal segments (O(k log k) for k entries); later
// lookups binary-search them (O(log k)) and read the density without
// touching the entry list. This is the role DP-SLAM 2.0's per-step
// "observation cache" plays, in memory proportional to the entries rather
// than to (cells x particles). Lookups outside the window walk the ancestry.
//
// Lengths here are in cells. Not thread-safe.
class AncestryMap {
 public:
  struct Options {
    double cell_size_m = 0.05;
    // The DP-SLAM 2.0 prior of an unobserved cell: stops per cell of
    // traversed length (L_PRIOR), and the traversed length with no stop a
    // first observation starts from (L_PRIOR_DIST).
    double prior_density_per_cell = 0;
    double prior_distance_cells = 4;
    // Half the side of the lookup window, in cells.
    int window_half_cells = 512;
    // Cells further than this from the origin are refused (runaway poses).
    int64_t max_abs_cell = 1 << 24;
  };

  explicit AncestryMap(const Options& options);
  AncestryMap(AncestryMap&&) noexcept;
  AncestryMap& operator=(AncestryMap&&) noexcept;
  ~AncestryMap();

  // --- Ancestry tree.
  // The root of the tree (one node, generation 0, no entries).
  int CreateRoot();
  // A new leaf under `parent`, born at `generation` (strictly after its
  // parent's). Marked new until EndStep: its entries are invisible to other
  // particles' lookups during this step.
  int CreateChild(int parent, int generation);
  int parent(int node) const { return nodes_[node].parent; }
  int generation(int node) const { return nodes_[node].generation; }
  int children(int node) const { return nodes_[node].children; }
  int64_t live_nodes() const { return live_nodes_; }

  // --- One filter step.
  // Numbers `leaves` (each particle's node, all of them the tree's leaves)
  // in depth-first order and centres the lookup window on the cell
  // (center_ix, center_iy). Returns each leaf's ordinal, in the order given.
  // Errors: Internal when the leaves are not exactly the tree's leaves.
  StatusOr<std::vector<int>> BeginStep(const std::vector<int>& leaves,
                                       int center_ix,
                                       int center_iy);

  // The stopping density (per cell of traversed length) of cell (ix, iy) as
  // the particle with this ordinal sees it: hits / distance of its deepest
  // ancestor's entry, the prior for an unknown cell.
  float Density(int ix, int iy, int ordinal) {
    const int w = WindowIndex(ix, iy);
    if (w < 0) return SlowLookup(ix, iy, ordinal).rho;
    if ((free_bits_[static_cast<size_t>(w) >> 6] >> (w & 63)) & 1) return 0;
    uint32_t index = window_index_[static_cast<size_t>(w)];
    if (index == 0) index = BuildSlot(w, ix, iy);
    Slot& slot = slots_[index - 1];
    if (slot.count == 1) return slot.rho;
    if (slot.cached_ordinal != ordinal) {
      slot.cached_ordinal = static_cast<uint16_t>(ordinal);
      slot.cached_rho = FindSegment(slot, ordinal).rho;
    }
    return slot.cached_rho;
  }

  // The same density for the lineage of `leaf`, without the window (walks
  // the ancestry): for read-outs between steps.
  float LeafDensity(int ix, int iy, int leaf) const;

  // Adds one ray's observation of cell (ix, iy) to the map of `node`: a
  // traversed length and whether the ray stopped there. `parent_ordinal` is
  // the ordinal (this step's numbering) of the particle `node` descends
  // from, or is: a new child's first entry in a cell starts from what that
  // particle saw (or the prior); a node that continues its particle (the
  // particle's only surviving child) amends its own entries. Call
  // BeginParticleUpdate before the first observation of each particle and
  // EndParticleUpdate after its last: within the window, a particle's
  // observations of a cell are summed in the cell's slot and written as one
  // entry at the end (rays near the sensor cross the same cells many times).
  void BeginParticleUpdate(int node, int parent_ordinal);
  Status AddObservation(int ix, int iy, float distance_cells, bool hit) {
    const int w = WindowIndex(ix, iy);
    if (w < 0) return AddObservationOutside(ix, iy, distance_cells, hit);
    uint32_t index = window_index_[static_cast<size_t>(w)];
    if (index == 0) index = BuildSlot(w, ix, iy);
    SlotState& slot = slot_states_[index - 1];
    if (slot.own_stamp != own_stamp_) {
      slot.own_stamp = own_stamp_;
      slot.own_hits = 0;
      slot.own_distance = 0;
      own_touched_.push_back(index);
      slot.own_x = ix;
      slot.own_y = iy;
    }
    slot.own_hits += hit ? 1.0f : 0.0f;
    slot.own_distance += distance_cells;
    return Status::Ok();
  }
  Status EndParticleUpdate();

  // Appends one pose to `node`'s stretch of trajectory.
  void AppendPath(int node, int step, const Rigid2d& map_T_base);

  // Removes a leaf that has no surviving descendant, its entries and path,
  // and then every ancestor left without children. Removal moves entries
  // within their cells: call ForgetLookups before the next lookup or
  // observation of the step.
  void RemoveDeadLeaf(int node);
  // Drops the window's lookup cache of this step (the ordinals stay); the
  // next lookups rebuild it from the entries as they are now.
  void ForgetLookups();
  // Merges every node that has a single child with that child (the parent
  // absorbs it: the child's entries become the parent's, replacing the
  // parent's own in cells both observed). Returns, for every node id, the
  // node it now lives in (itself when not merged).
  std::vector<int> MergeSingleChildChains();
  // Clears the new marks of this step's children.
  void EndStep();

  // --- Read-out.
  // The trajectory of `leaf`'s lineage: (step, pose) in step order.
  std::vector<std::pair<int, Rigid2d>> Path(int leaf) const;
  // Calls f(ix, iy, hits, distance_cells) for every observed cell as `leaf`
  // sees it (its lineage's deepest entry).
  template <typename F>
  void ForEachCellOf(int leaf, F&& f) const;
  // Bounding box of the cells any entry touches; false when empty.
  bool Bounds(int& min_ix, int& min_iy, int& max_ix, int& max_iy) const;

  struct Memory {
    int64_t nodes = 0;
    int64_t entries = 0;
    int64_t observed_cells = 0;
    int64_t bytes = 0;  // Capacity of every structure, approximately.
  };
  Memory MemoryUse() const;

 private:
  static constexpr int kTileBits = 6;
  static constexpr int kTileSide = 1 << kTileBits;
  static constexpr int kTileCells = kTileSide * kTileSide;
  static constexpr uint32_t kNoBlock = 0xffffffffu;

  struct Entry {
    uint32_t node;
    uint32_t source;  // Index of this entry in its node's refs.
    float hits;
    float distance;  // Cells.
    // Generation of the node whose entry this one was derived from (-1: the
    // prior). A child's entry derived at or after its parent's generation
    // replaces an entry of that parent when the two merge (DP-SLAM's
    // parentGen); otherwise the parent has none in this cell.
    int32_t derived_generation;
  };
  struct Cell {
    uint32_t block = kNoBlock;
    uint16_t size = 0;
    uint8_t capacity_log2 = 0;
  };
  struct Tile {
    std::array<Cell, kTileCells> cells;
    int tx = 0;
    int ty = 0;
  };
  struct Ref {
    uint32_t cell;  // tile index << kTileBits * 2 | cell in tile.
    uint32_t pos;   // Position in the cell's entry list.
  };
  struct PathPose {
    int step;
    double x, y, theta;
  };
  struct Node {
    int parent = -1;
    int children = 0;
    int generation = 0;
    bool alive = false;
    bool fresh = false;  // Created this step.
    int lo = 0;
    int hi = 0;
    int preorder = 0;  // Depth-first visiting order this step.
    std::vector<Ref> refs;
    std::vector<PathPose> path;
  };
  // The lookup cache of one window cell for one step, in the step's arena
  // (slots_), created at the cell's first lookup: the arena is filled in
  // the order rays first cross cells, and later samples trace nearly the
  // same rays, so its accesses stay local. 16 bytes, four to a cache line:
  // the scoring reads nothing else of a cell (the rest is in slot_states_,
  // for the map update).
  struct Slot {
    int32_t first = 0;                 // Into segments_.
    uint16_t count = 0;                // Segments; 1: rho holds for all.
    uint16_t cached_ordinal = 0xffff;  // The last multi-segment lookup.
    float rho = 0;
    float cached_rho = 0;
  };
  struct SlotState {
    int32_t pos = -1;             // Entry position (count 1), -1: the prior.
    uint32_t cell_id = kNoBlock;  // kNoBlock: no tile there yet.
    // The particle update being summed here, and its sums.
    uint32_t own_stamp = 0;
    float own_hits = 0;
    float own_distance = 0;
    int32_t own_x = 0, own_y = 0;
  };
  // 8 bytes. Ordinals fit in 16 bits (at most 10,000 particles), positions
  // too (Cell::size). The density is copied from the entry when the slot is
  // built: a lookup that changes ordinal then reads only the segments, where
  // reading the entry (through the tile and the entry pool) was the filter's
  // most frequent cache miss (over half of Density's time on Freiburg 079).
  struct Segment {
    uint16_t start;         // First ordinal.
    uint16_t pos_plus_one;  // Entry position in the cell + 1, 0 for the prior.
    float rho;              // The entry's density at the slot's building.
    int32_t pos() const { return static_cast<int32_t>(pos_plus_one) - 1; }
  };
  static Segment MakeSegment(int start, int32_t pos, float rho) {
    return {static_cast<uint16_t>(start), static_cast<uint16_t>(pos + 1), rho};
  }
  // What a lookup outside the window finds.
  struct Found {
    int32_t pos;  // -1 for the prior.
    float rho;
  };

  // Cell storage.
  int32_t FindTileIndex(int ix, int iy) const;
  Tile* FindTile(int ix, int iy) const;
  StatusOr<uint32_t> CellIdFor(int ix, int iy);  // Creates the tile.
  Cell& CellAt(uint32_t id) {
    return tiles_[id >> (2 * kTileBits)]->cells[id & (kTileCells - 1)];
  }
  const Cell& CellAt(uint32_t id) const {
    return tiles_[id >> (2 * kTileBits)]->cells[id & (kTileCells - 1)];
  }
  Entry* EntryAt(uint32_t offset) const {
    return chunks_[offset >> kMaxBlockLog2].get() +
           (offset & ((1u << kMaxBlockLog2) - 1));
  }
  // Asks for a cell's entries (the first and the last, where appends and
  // swap-removals go) to be brought into the cache.
  static constexpr size_t kPrefetchAhead = 16;
  void PrefetchEntries(uint32_t cell_id) const {
    const Cell& cell = CellAt(cell_id);
    if (cell.block == kNoBlock) return;
    const Entry* entries = EntryAt(cell.block);
    __builtin_prefetch(entries);
    __builtin_prefetch(entries + cell.size);
  }
  // In a loop over a node's refs at i: the cell kPrefetchAhead refs ahead,
  // the entries of the one half as far.
  void PrefetchAhead(const std::vector<Ref>& refs, size_t i) const {
    if (i + kPrefetchAhead < refs.size()) {
      __builtin_prefetch(&CellAt(refs[i + kPrefetchAhead].cell));
    }
    if (i + kPrefetchAhead / 2 < refs.size()) {
      PrefetchEntries(refs[i + kPrefetchAhead / 2].cell);
    }
  }
  Entry* Entries(const Cell& cell) { return EntryAt(cell.block); }
  const Entry* Entries(const Cell& cell) const { return EntryAt(cell.block); }
  // A buddy allocator of entry blocks of 2^k entries (k <= kMaxBlockLog2)
  // in chunks of 2^kMaxBlockLog2: a freed block merges with its free buddy,
  // so the churn of the cells around the robot (a crowd of new entries every
  // step, pruned the next) does not fragment the pool.
  uint32_t AllocateBlock(int log2);
  void FreeBlock(uint32_t block, int log2);
  void LinkFree(uint32_t block, int log2);
  void UnlinkFree(uint32_t block, int log2);
  // Appends an entry to the cell (growing its block); returns its position.
  uint32_t PushEntry(uint32_t cell_id, const Entry& entry);
  // Swap-removes the entry at `pos`, fixing the moved entry's ref.
  void RemoveEntry(uint32_t cell_id, uint32_t pos);

  float DensityOf(const Entry& e) const {
    return e.hits > 0 ? e.hits / e.distance : 0.0f;
  }
  // The window position of a cell (8 x 8 blocks, for locality along rays
  // in any direction), or -1 outside the window.
  int WindowIndex(int ix, int iy) const {
    const int wx = ix - window_x0_;
    const int wy = iy - window_y0_;
    if (static_cast<unsigned>(wx) >= static_cast<unsigned>(window_side_) ||
        static_cast<unsigned>(wy) >= static_cast<unsigned>(window_side_)) {
      return -1;
    }
    return (((wy >> 3) * (window_side_ >> 3) + (wx >> 3)) << 6) |
           ((wy & 7) << 3) | (wx & 7);
  }
  // Creates the slot of window position w (cell ix, iy); returns its index
  // + 1.
  uint32_t BuildSlot(int w, int ix, int iy);
  void MarkFree(int w) {
    free_bits_[static_cast<size_t>(w) >> 6] |= uint64_t{1} << (w & 63);
  }
  const Segment& FindSegment(const Slot& slot, int ordinal) const {
    // The last segment starting at or before the ordinal.
    const Segment* it = segments_.data() + slot.first;
    int count = slot.count;
    while (count > 1) {
      const int half = count / 2;
      if (it[half].start <= ordinal) {
        it += half;
        count -= half;
      } else {
        count = half;
      }
    }
    return *it;
  }
  // The entry of cell (ix, iy) of the deepest ancestor of `leaf` (walking the
  // ancestry), or the prior; SlowLookup starts at an ordinal's leaf.
  Found LookupFrom(int ix, int iy, int leaf) const;
  Found SlowLookup(int ix, int iy, int ordinal) const {
    return LookupFrom(ix, iy, leaf_of_ordinal_[ordinal]);
  }
  int FreshNodeSlot();
  Status AddObservationOutside(int ix, int iy, float distance, bool hit);
  // Writes `hits` and `distance` into the current particle's entry of the
  // cell, creating it from `pos` (the entry the particle's parent sees, -1
  // for the prior) or amending it when `pos` is the particle's own.
  void WriteEntry(uint32_t cell_id, int32_t pos, float hits, float distance);
  void ReleaseNode(int id);
  // Children lists of the live nodes (child_start_, child_list_).
  void BuildChildren();
  void Absorb(int parent_id, int child_id);

  Options options_;
  // Tiles and the directory that finds them.
  std::vector<std::unique_ptr<Tile>> tiles_;
  std::vector<int32_t> directory_;  // Tile index or -1.
  int dir_tx0_ = 0, dir_ty0_ = 0, dir_w_ = 0, dir_h_ = 0;
  // Entry blocks: chunks, the class of the free block starting at each slot
  // (-1: none), and a free list per class linked through the blocks'
  // first entries (node: next, source: previous).
  static constexpr int kMaxBlockLog2 = 16;
  std::vector<std::unique_ptr<Entry[]>> chunks_;
  std::vector<int8_t> free_class_;
  std::array<uint32_t, kMaxBlockLog2 + 1> free_head_;
  int64_t entries_ = 0;
  int64_t observed_cells_ = 0;
  // Ancestry nodes (ids recycled).
  std::vector<Node> nodes_;
  std::vector<int> free_nodes_;
  int64_t live_nodes_ = 0;
  int root_ = -1;
  std::vector<int> fresh_nodes_;
  std::vector<int> child_start_;
  std::vector<int> child_list_;
  std::vector<int> leaf_of_ordinal_;
  int num_leaves_ = 0;
  // Window cache.
  int window_side_ = 0;
  int window_x0_ = 0, window_y0_ = 0;
  std::vector<uint32_t> window_index_;  // Slot index + 1; 0: none yet.
  // One bit per window position: its slot is built and every lineage sees
  // density 0 there (free space, which most of a ray crosses). 1/32 of
  // window_index_'s size, so that it stays in the cache where the index and
  // the slots do not.
  std::vector<uint64_t> free_bits_;
  std::vector<uint32_t> touched_;  // Window positions with a slot.
  std::vector<Slot> slots_;
  std::vector<SlotState> slot_states_;  // Beside slots_, index for index.
  std::vector<Segment> segments_;
  uint32_t own_stamp_ = 0;
  std::vector<uint32_t> own_touched_;  // Slots the current particle summed.
  // The particle being drawn into the map.
  int update_node_ = -1;
  int update_ordinal_ = 0;
  // Scratch.
  struct Range {
    int preorder;
    int lo, hi;
    int32_t pos;
    float rho;
  };
  std::vector<Range> ranges_;
  std::vector<int> stack_;
};

template <typename F>
void AncestryMap::ForEachCellOf(int leaf, F&& f) const {
  // Depth of every node on the lineage; -1 elsewhere.
  std::vector<int> depth(nodes_.size(), -1);
  int d = 0;
  std::vector<int> chain;
  for (int n = leaf; n >= 0; n = nodes_[n].parent) chain.push_back(n);
  for (auto it = chain.rbegin(); it != chain.rend(); ++it) depth[*it] = d++;
  for (const auto& tile : tiles_) {
    for (int k = 0; k < kTileCells; ++k) {
      const Cell& cell = tile->cells[k];
      if (cell.size == 0) continue;
      const Entry* entries = Entries(cell);
      int best = -1;
      for (int e = 0; e < cell.size; ++e) {
        const int dn = depth[entries[e].node];
        if (dn >= 0 && (best < 0 || dn > depth[entries[best].node])) best = e;
      }
      if (best < 0) continue;
      f(tile->tx * kTileSide + (k & (kTileSide - 1)),
        tile->ty * kTileSide + (k >> kTileBits),
        entries[best].hits,
        entries[best].distance);
    }
  }
}

}  // namespace rfs::slam::internal

#endif  // RFS_SLAM_INTERNAL_ANCESTRY_MAP_H_
