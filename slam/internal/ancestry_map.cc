#include "slam/internal/ancestry_map.h"

#include <algorithm>
#include <cstdlib>
#include <string>

namespace rfs::slam::internal {

AncestryMap::AncestryMap(const Options& options) : options_(options) {
  free_head_.fill(kNoBlock);
  // A multiple of the 8-cell blocks.
  window_side_ = 16 * ((std::max(1, options_.window_half_cells) + 7) / 8);
  window_index_.assign(static_cast<size_t>(window_side_) * window_side_, 0);
  free_bits_.assign((window_index_.size() + 63) / 64, 0);
}
AncestryMap::AncestryMap(AncestryMap&&) noexcept = default;
AncestryMap& AncestryMap::operator=(AncestryMap&&) noexcept = default;
AncestryMap::~AncestryMap() = default;

// ---------------------------------------------------------------- storage

int32_t AncestryMap::FindTileIndex(int ix, int iy) const {
  const int tx = (ix >> kTileBits) - dir_tx0_;
  const int ty = (iy >> kTileBits) - dir_ty0_;
  if (static_cast<unsigned>(tx) >= static_cast<unsigned>(dir_w_) ||
      static_cast<unsigned>(ty) >= static_cast<unsigned>(dir_h_)) {
    return -1;
  }
  return directory_[static_cast<size_t>(ty) * dir_w_ + tx];
}

AncestryMap::Tile* AncestryMap::FindTile(int ix, int iy) const {
  const int32_t index = FindTileIndex(ix, iy);
  return index < 0 ? nullptr : tiles_[index].get();
}

StatusOr<uint32_t> AncestryMap::CellIdFor(int ix, int iy) {
  if (std::abs(static_cast<int64_t>(ix)) > options_.max_abs_cell ||
      std::abs(static_cast<int64_t>(iy)) > options_.max_abs_cell) {
    return ResourceExhaustedError(
        "cell (" + std::to_string(ix) + ", " + std::to_string(iy) +
        ") lies beyond DpSlamOptions.max_map_extent_m of the map origin");
  }
  const int tx = ix >> kTileBits;
  const int ty = iy >> kTileBits;
  if (tx < dir_tx0_ || ty < dir_ty0_ || tx >= dir_tx0_ + dir_w_ ||
      ty >= dir_ty0_ + dir_h_) {
    // Grow the directory to cover the tile with room to spare on the side
    // it grows towards (a robot keeps going the same way).
    int x0 = dir_w_ == 0 ? tx - 4 : std::min(dir_tx0_, tx - 4);
    int y0 = dir_h_ == 0 ? ty - 4 : std::min(dir_ty0_, ty - 4);
    int x1 = dir_w_ == 0 ? tx + 5 : std::max(dir_tx0_ + dir_w_, tx + 5);
    int y1 = dir_h_ == 0 ? ty + 5 : std::max(dir_ty0_ + dir_h_, ty + 5);
    std::vector<int32_t> grown(static_cast<size_t>(x1 - x0) * (y1 - y0), -1);
    for (int y = 0; y < dir_h_; ++y) {
      for (int x = 0; x < dir_w_; ++x) {
        grown[static_cast<size_t>(y + dir_ty0_ - y0) * (x1 - x0) +
              (x + dir_tx0_ - x0)] =
            directory_[static_cast<size_t>(y) * dir_w_ + x];
      }
    }
    directory_ = std::move(grown);
    dir_tx0_ = x0;
    dir_ty0_ = y0;
    dir_w_ = x1 - x0;
    dir_h_ = y1 - y0;
  }
  int32_t& index =
      directory_[static_cast<size_t>(ty - dir_ty0_) * dir_w_ + (tx - dir_tx0_)];
  if (index < 0) {
    if (tiles_.size() >= (size_t{1} << (32 - 2 * kTileBits))) {
      return ResourceExhaustedError("the map has too many tiles");
    }
    index = static_cast<int32_t>(tiles_.size());
    tiles_.push_back(std::make_unique<Tile>());
    tiles_.back()->tx = tx;
    tiles_.back()->ty = ty;
  }
  const uint32_t local = static_cast<uint32_t>(
      (iy & (kTileSide - 1)) << kTileBits | (ix & (kTileSide - 1)));
  return static_cast<uint32_t>(index) << (2 * kTileBits) | local;
}

void AncestryMap::LinkFree(uint32_t block, int log2) {
  Entry* e = EntryAt(block);
  e->node = free_head_[log2];
  e->source = kNoBlock;
  if (free_head_[log2] != kNoBlock) EntryAt(free_head_[log2])->source = block;
  free_head_[log2] = block;
  free_class_[block] = static_cast<int8_t>(log2);
}

void AncestryMap::UnlinkFree(uint32_t block, int log2) {
  const Entry* e = EntryAt(block);
  const uint32_t next = e->node, previous = e->source;
  if (previous != kNoBlock) {
    EntryAt(previous)->node = next;
  } else {
    free_head_[log2] = next;
  }
  if (next != kNoBlock) EntryAt(next)->source = previous;
  free_class_[block] = -1;
}

uint32_t AncestryMap::AllocateBlock(int log2) {
  int k = log2;
  while (k <= kMaxBlockLog2 && free_head_[k] == kNoBlock) ++k;
  uint32_t block;
  if (k > kMaxBlockLog2) {
    block = static_cast<uint32_t>(chunks_.size()) << kMaxBlockLog2;
    chunks_.push_back(std::make_unique<Entry[]>(size_t{1} << kMaxBlockLog2));
    free_class_.resize(chunks_.size() << kMaxBlockLog2, -1);
    k = kMaxBlockLog2;
  } else {
    block = free_head_[k];
    UnlinkFree(block, k);
  }
  while (k > log2) {  // Split, keeping the lower half.
    --k;
    LinkFree(block + (1u << k), k);
  }
  return block;
}

void AncestryMap::FreeBlock(uint32_t block, int log2) {
  int k = log2;
  while (k < kMaxBlockLog2) {
    const uint32_t buddy = block ^ (1u << k);
    if (free_class_[buddy] != k) break;
    UnlinkFree(buddy, k);
    block = std::min(block, buddy);
    ++k;
  }
  LinkFree(block, k);
}

uint32_t AncestryMap::PushEntry(uint32_t cell_id, const Entry& entry) {
  Cell& cell = CellAt(cell_id);
  if (cell.block == kNoBlock) {
    cell.block = AllocateBlock(0);
    cell.capacity_log2 = 0;
    ++observed_cells_;
  } else if (cell.size == (1u << cell.capacity_log2)) {
    const uint32_t grown = AllocateBlock(cell.capacity_log2 + 1);
    std::copy_n(EntryAt(cell.block), cell.size, EntryAt(grown));
    FreeBlock(cell.block, cell.capacity_log2);
    cell.block = grown;
    ++cell.capacity_log2;
  }
  EntryAt(cell.block)[cell.size] = entry;
  ++entries_;
  return cell.size++;
}

void AncestryMap::RemoveEntry(uint32_t cell_id, uint32_t pos) {
  Cell& cell = CellAt(cell_id);
  Entry* entries = Entries(cell);
  const uint32_t last = cell.size - 1u;
  if (pos != last) {
    entries[pos] = entries[last];
    nodes_[entries[pos].node].refs[entries[pos].source].pos = pos;
  }
  --cell.size;
  --entries_;
  if (cell.size == 0) {
    FreeBlock(cell.block, cell.capacity_log2);
    cell.block = kNoBlock;
    cell.capacity_log2 = 0;
    --observed_cells_;
  } else if (cell.capacity_log2 >= 1 &&
             cell.size <= (1u << cell.capacity_log2) / 2) {
    // Give back the half of a block that the entries no longer fill: the
    // crowd of hypotheses in the cells around the robot comes and goes, and
    // blocks kept at their largest size would hold most of the pool.
    const uint32_t shrunk = AllocateBlock(cell.capacity_log2 - 1);
    std::copy_n(EntryAt(cell.block), cell.size, EntryAt(shrunk));
    FreeBlock(cell.block, cell.capacity_log2);
    cell.block = shrunk;
    --cell.capacity_log2;
  }
}

// ---------------------------------------------------------------- the tree

int AncestryMap::FreshNodeSlot() {
  int id;
  if (!free_nodes_.empty()) {
    id = free_nodes_.back();
    free_nodes_.pop_back();
  } else {
    id = static_cast<int>(nodes_.size());
    nodes_.emplace_back();
  }
  Node& node = nodes_[id];
  node.parent = -1;
  node.children = 0;
  node.generation = 0;
  node.alive = true;
  node.fresh = false;
  node.lo = node.hi = 0;
  node.refs.clear();
  node.path.clear();
  ++live_nodes_;
  return id;
}

int AncestryMap::CreateRoot() {
  const int id = FreshNodeSlot();
  root_ = id;
  return id;
}

int AncestryMap::CreateChild(int parent, int generation) {
  const int id = FreshNodeSlot();
  Node& node = nodes_[id];
  node.parent = parent;
  node.generation = generation;
  node.fresh = true;
  ++nodes_[parent].children;
  fresh_nodes_.push_back(id);
  return id;
}

void AncestryMap::AppendPath(int node, int step, const Rigid2d& map_T_base) {
  nodes_[node].path.push_back(
      {step, map_T_base.x(), map_T_base.y(), map_T_base.theta()});
}

void AncestryMap::ReleaseNode(int id) {
  Node& node = nodes_[id];
  node.alive = false;
  node.fresh = false;
  std::vector<Ref>().swap(node.refs);
  std::vector<PathPose>().swap(node.path);
  free_nodes_.push_back(id);
  --live_nodes_;
}

void AncestryMap::RemoveDeadLeaf(int id) {
  while (id >= 0 && nodes_[id].alive && nodes_[id].children == 0) {
    Node& node = nodes_[id];
    // One entry per node per cell, so removing one never moves another of
    // this node's entries. Prefetched ahead as in EndParticleUpdate; the
    // entry that moves into the hole is the cell's last.
    const size_t n = node.refs.size();
    for (size_t i = 0; i < n; ++i) {
      PrefetchAhead(node.refs, i);
      RemoveEntry(node.refs[i].cell, node.refs[i].pos);
    }
    const int parent = node.parent;
    ReleaseNode(id);
    if (parent < 0) break;
    --nodes_[parent].children;
    id = parent;
  }
}

void AncestryMap::BuildChildren() {
  child_start_.assign(nodes_.size() + 1, 0);
  for (size_t n = 0; n < nodes_.size(); ++n) {
    if (nodes_[n].alive && nodes_[n].parent >= 0) {
      ++child_start_[nodes_[n].parent + 1];
    }
  }
  for (size_t n = 0; n < nodes_.size(); ++n) {
    child_start_[n + 1] += child_start_[n];
  }
  child_list_.assign(child_start_.back(), -1);
  std::vector<int> fill(child_start_.begin(), child_start_.end() - 1);
  for (size_t n = 0; n < nodes_.size(); ++n) {
    if (nodes_[n].alive && nodes_[n].parent >= 0) {
      child_list_[fill[nodes_[n].parent]++] = static_cast<int>(n);
    }
  }
}

void AncestryMap::Absorb(int parent_id, int child_id) {
  Node& parent = nodes_[parent_id];
  Node& child = nodes_[child_id];
  const size_t n = child.refs.size();
  for (size_t i = 0; i < n; ++i) {
    PrefetchAhead(child.refs, i);
    const Ref ref = child.refs[i];
    Cell& cell = CellAt(ref.cell);
    Entry* entries = Entries(cell);
    Entry& e = entries[ref.pos];
    if (e.derived_generation >= parent.generation) {
      // The child's entry grew out of one the parent (or a node it absorbed
      // earlier) holds in this cell: it supersedes it.
      int found = -1;
      for (int k = 0; k < cell.size; ++k) {
        if (entries[k].node == static_cast<uint32_t>(parent_id)) {
          found = k;
          break;
        }
      }
      if (found >= 0) {
        entries[found].hits = e.hits;
        entries[found].distance = e.distance;
        RemoveEntry(ref.cell, ref.pos);
        continue;
      }
    }
    e.node = static_cast<uint32_t>(parent_id);
    e.source = static_cast<uint32_t>(parent.refs.size());
    parent.refs.push_back(ref);
  }
  parent.path.insert(parent.path.end(), child.path.begin(), child.path.end());
  parent.children = child.children;
  ReleaseNode(child_id);
}

std::vector<int> AncestryMap::MergeSingleChildChains() {
  std::vector<int> home(nodes_.size());
  for (size_t n = 0; n < nodes_.size(); ++n) home[n] = static_cast<int>(n);
  BuildChildren();
  std::vector<int> todo = {root_};
  std::vector<int> kids;
  while (!todo.empty()) {
    const int a = todo.back();
    todo.pop_back();
    // The node's current children, following absorbed ones down the chain.
    kids.assign(child_list_.begin() + child_start_[a],
                child_list_.begin() + child_start_[a + 1]);
    while (kids.size() == 1) {
      const int c = kids[0];
      kids.assign(child_list_.begin() + child_start_[c],
                  child_list_.begin() + child_start_[c + 1]);
      Absorb(a, c);
      home[c] = a;
      for (int k : kids) nodes_[k].parent = a;
    }
    for (int k : kids) todo.push_back(k);
  }
  return home;
}

void AncestryMap::EndStep() {
  for (int id : fresh_nodes_) nodes_[id].fresh = false;
  fresh_nodes_.clear();
}

StatusOr<std::vector<int>> AncestryMap::BeginStep(
    const std::vector<int>& leaves, int center_ix, int center_iy) {
  BuildChildren();
  // Depth-first numbering of the leaves.
  int ordinal = 0, visited = 0;
  leaf_of_ordinal_.clear();
  std::vector<std::pair<int, bool>> stack = {{root_, false}};
  while (!stack.empty()) {
    auto [n, done] = stack.back();
    stack.pop_back();
    Node& node = nodes_[n];
    if (done) {
      node.hi = ordinal;
      continue;
    }
    node.lo = ordinal;
    node.preorder = visited++;
    const int first = child_start_[n], last = child_start_[n + 1];
    if (first == last) {
      node.hi = ++ordinal;
      leaf_of_ordinal_.push_back(n);
      continue;
    }
    stack.push_back({n, true});
    for (int k = last - 1; k >= first; --k)
      stack.push_back({child_list_[k], false});
  }
  num_leaves_ = ordinal;
  std::vector<int> ordinals;
  ordinals.reserve(leaves.size());
  for (int leaf : leaves) {
    const Node& node = nodes_[leaf];
    if (!node.alive || node.hi != node.lo + 1 ||
        child_start_[leaf] != child_start_[leaf + 1]) {
      return InternalError("DP-SLAM ancestry: particle node " +
                           std::to_string(leaf) + " is not a leaf");
    }
    ordinals.push_back(node.lo);
  }
  if (static_cast<int>(leaves.size()) != num_leaves_) {
    return InternalError("DP-SLAM ancestry: " + std::to_string(num_leaves_) +
                         " leaves for " + std::to_string(leaves.size()) +
                         " particles");
  }
  ForgetLookups();
  window_x0_ = center_ix - window_side_ / 2;
  window_y0_ = center_iy - window_side_ / 2;
  return ordinals;
}

void AncestryMap::ForgetLookups() {
  for (uint32_t w : touched_) {
    window_index_[w] = 0;
    free_bits_[w >> 6] = 0;
  }
  touched_.clear();
  slots_.clear();
  slot_states_.clear();
  segments_.clear();
  own_touched_.clear();
}

// ---------------------------------------------------------------- lookups

uint32_t AncestryMap::BuildSlot(int w, int ix, int iy) {
  slots_.emplace_back();
  slot_states_.emplace_back();
  const uint32_t index = static_cast<uint32_t>(slots_.size());
  window_index_[static_cast<size_t>(w)] = index;
  touched_.push_back(static_cast<uint32_t>(w));
  Slot& slot = slots_.back();
  SlotState& state = slot_states_.back();
  slot.count = 1;
  slot.rho = static_cast<float>(options_.prior_density_per_cell);
  state.pos = -1;
  const int32_t tile_index = FindTileIndex(ix, iy);
  if (tile_index < 0) return index;
  const uint32_t local = static_cast<uint32_t>(
      (iy & (kTileSide - 1)) << kTileBits | (ix & (kTileSide - 1)));
  state.cell_id = static_cast<uint32_t>(tile_index) << (2 * kTileBits) | local;
  const Cell& cell = tiles_[tile_index]->cells[local];
  if (cell.size == 0) return index;
  const Entry* entries = Entries(cell);
  ranges_.clear();
  for (int k = 0; k < cell.size; ++k) {
    const Node& node = nodes_[entries[k].node];
    if (node.fresh) continue;  // This step's children: not seen by others.
    ranges_.push_back(
        {node.preorder, node.lo, node.hi, k, DensityOf(entries[k])});
  }
  if (ranges_.empty()) return index;
  if (ranges_.size() == 1 && ranges_[0].lo == 0 &&
      ranges_[0].hi >= num_leaves_) {
    slot.rho = ranges_[0].rho;
    state.pos = ranges_[0].pos;
    if (slot.rho == 0) MarkFree(w);
    return index;
  }
  // Innermost-range segments of [0, num_leaves): outer ranges first, i.e.
  // by lo and then by hi downwards, which for the tree's nested ranges is
  // the nodes' depth-first order (no two live nodes share a range: every
  // inner node has two children or more). An insertion sort on that one
  // key for the few entries most cells hold.
  if (ranges_.size() > 24) {
    std::sort(
        ranges_.begin(), ranges_.end(), [](const Range& a, const Range& b) {
          return a.preorder < b.preorder;
        });
  } else {
    for (size_t i = 1; i < ranges_.size(); ++i) {
      const Range r = ranges_[i];
      size_t j = i;
      for (; j > 0 && ranges_[j - 1].preorder > r.preorder; --j) {
        ranges_[j] = ranges_[j - 1];
      }
      ranges_[j] = r;
    }
  }
  const size_t first = segments_.size();
  const float prior = static_cast<float>(options_.prior_density_per_cell);
  auto emit = [&](int start, int32_t pos, float rho) {
    if (start >= num_leaves_) return;
    if (segments_.size() > first) {
      Segment& last = segments_.back();
      if (last.start == start) {
        last.pos_plus_one = static_cast<uint16_t>(pos + 1);
        last.rho = rho;
        if (segments_.size() > first + 1 &&
            segments_[segments_.size() - 2].pos() == pos) {
          segments_.pop_back();
        }
        return;
      }
      if (last.pos() == pos) return;
    }
    segments_.push_back(MakeSegment(start, pos, rho));
  };
  emit(0, -1, prior);
  stack_.clear();
  auto close_until = [&](int limit) {
    while (!stack_.empty() && ranges_[stack_.back()].hi <= limit) {
      const int end = ranges_[stack_.back()].hi;
      stack_.pop_back();
      if (stack_.empty()) {
        emit(end, -1, prior);
      } else {
        const Range& outer = ranges_[stack_.back()];
        emit(end, outer.pos, outer.rho);
      }
    }
  };
  for (size_t r = 0; r < ranges_.size(); ++r) {
    close_until(ranges_[r].lo);
    emit(ranges_[r].lo, ranges_[r].pos, ranges_[r].rho);
    stack_.push_back(static_cast<int>(r));
  }
  close_until(num_leaves_ + 1);
  const size_t count = segments_.size() - first;
  if (count == 1) {
    slot.rho = segments_[first].rho;
    state.pos = segments_[first].pos();
    segments_.pop_back();
    if (slot.rho == 0) MarkFree(w);
    return index;
  }
  if (std::all_of(segments_.begin() + static_cast<std::ptrdiff_t>(first),
                  segments_.end(),
                  [](const Segment& s) { return s.rho == 0; })) {
    MarkFree(w);
  }
  slot.first = static_cast<int32_t>(first);
  slot.count = static_cast<uint16_t>(count);
  return index;
}

AncestryMap::Found AncestryMap::LookupFrom(int ix, int iy, int leaf) const {
  const Found prior = {-1, static_cast<float>(options_.prior_density_per_cell)};
  const Tile* tile = FindTile(ix, iy);
  if (tile == nullptr) return prior;
  const Cell& cell =
      tile->cells[(iy & (kTileSide - 1)) << kTileBits | (ix & (kTileSide - 1))];
  if (cell.size == 0) return prior;
  const Entry* entries = Entries(cell);
  for (int n = leaf; n >= 0; n = nodes_[n].parent) {
    for (int k = 0; k < cell.size; ++k) {
      if (entries[k].node == static_cast<uint32_t>(n)) {
        return Found{k, DensityOf(entries[k])};
      }
    }
  }
  return prior;
}

float AncestryMap::LeafDensity(int ix, int iy, int leaf) const {
  return LookupFrom(ix, iy, leaf).rho;
}

// ---------------------------------------------------------------- updates

void AncestryMap::BeginParticleUpdate(int node, int parent_ordinal) {
  update_node_ = node;
  update_ordinal_ = parent_ordinal;
  own_touched_.clear();
  if (++own_stamp_ == 0) {
    for (SlotState& state : slot_states_) state.own_stamp = 0;
    own_stamp_ = 1;
  }
}

void AncestryMap::WriteEntry(uint32_t cell_id,
                             int32_t pos,
                             float hits,
                             float distance) {
  if (pos >= 0) {
    Entry& base = Entries(CellAt(cell_id))[pos];
    if (base.node == static_cast<uint32_t>(update_node_)) {
      // The particle continues its own node: amend in place.
      base.hits += hits;
      base.distance += distance;
      return;
    }
  }
  Entry fresh;
  fresh.node = static_cast<uint32_t>(update_node_);
  fresh.source = static_cast<uint32_t>(nodes_[update_node_].refs.size());
  if (pos >= 0) {
    const Entry& base = Entries(CellAt(cell_id))[pos];
    fresh.hits = base.hits + hits;
    fresh.distance = base.distance + distance;
    fresh.derived_generation = nodes_[base.node].generation;
  } else {
    fresh.hits = hits;
    fresh.distance =
        static_cast<float>(options_.prior_distance_cells) + distance;
    fresh.derived_generation = -1;
  }
  const uint32_t new_pos = PushEntry(cell_id, fresh);
  nodes_[update_node_].refs.push_back({cell_id, new_pos});
}

Status AncestryMap::AddObservationOutside(int ix,
                                          int iy,
                                          float distance,
                                          bool hit) {
  const float hits = hit ? 1.0f : 0.0f;
  RFS_ASSIGN_OR_RETURN(const uint32_t cell_id, CellIdFor(ix, iy));
  const Cell& cell = CellAt(cell_id);
  if (cell.size > 0) {
    Entry* entries = Entries(cell);
    for (int k = 0; k < cell.size; ++k) {
      if (entries[k].node == static_cast<uint32_t>(update_node_)) {
        // Written earlier in this update (or the particle's own node).
        entries[k].hits += hits;
        entries[k].distance += distance;
        return Status::Ok();
      }
    }
  }
  WriteEntry(cell_id, SlowLookup(ix, iy, update_ordinal_).pos, hits, distance);
  return Status::Ok();
}

Status AncestryMap::EndParticleUpdate() {
  // A new node's refs, written once, take exactly their size: most of the
  // particles' memory sits in the leaves of the tree.
  std::vector<Ref>& refs = nodes_[update_node_].refs;
  if (refs.empty()) refs.reserve(own_touched_.size());
  const size_t n = own_touched_.size();
  for (size_t i = 0; i < n; ++i) {
    // The cells are scattered over the map: fetch a cell kPrefetchAhead
    // slots ahead and its entries half as far ahead, so that WriteEntry
    // (which reads the entry it derives from, then appends) seldom waits.
    if (i + kPrefetchAhead < n) {
      const SlotState& ahead =
          slot_states_[own_touched_[i + kPrefetchAhead] - 1];
      if (ahead.cell_id != kNoBlock) __builtin_prefetch(&CellAt(ahead.cell_id));
    }
    if (i + kPrefetchAhead / 2 < n) {
      const SlotState& ahead =
          slot_states_[own_touched_[i + kPrefetchAhead / 2] - 1];
      if (ahead.cell_id != kNoBlock) PrefetchEntries(ahead.cell_id);
    }
    const Slot& lookup = slots_[own_touched_[i] - 1];
    SlotState& slot = slot_states_[own_touched_[i] - 1];
    if (slot.cell_id == kNoBlock) {
      RFS_ASSIGN_OR_RETURN(slot.cell_id, CellIdFor(slot.own_x, slot.own_y));
    }
    const int32_t pos = lookup.count == 1
                            ? slot.pos
                            : FindSegment(lookup, update_ordinal_).pos();
    WriteEntry(slot.cell_id, pos, slot.own_hits, slot.own_distance);
  }
  own_touched_.clear();
  return Status::Ok();
}

// ---------------------------------------------------------------- read-out

std::vector<std::pair<int, Rigid2d>> AncestryMap::Path(int leaf) const {
  std::vector<int> chain;
  for (int n = leaf; n >= 0; n = nodes_[n].parent) chain.push_back(n);
  std::vector<std::pair<int, Rigid2d>> path;
  for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
    for (const PathPose& p : nodes_[*it].path) {
      path.push_back({p.step, Rigid2d(p.x, p.y, p.theta)});
    }
  }
  return path;
}

bool AncestryMap::Bounds(int& min_ix,
                         int& min_iy,
                         int& max_ix,
                         int& max_iy) const {
  bool any = false;
  for (const auto& tile : tiles_) {
    for (int k = 0; k < kTileCells; ++k) {
      if (tile->cells[k].size == 0) continue;
      const int ix = tile->tx * kTileSide + (k & (kTileSide - 1));
      const int iy = tile->ty * kTileSide + (k >> kTileBits);
      if (!any) {
        min_ix = max_ix = ix;
        min_iy = max_iy = iy;
        any = true;
      } else {
        min_ix = std::min(min_ix, ix);
        max_ix = std::max(max_ix, ix);
        min_iy = std::min(min_iy, iy);
        max_iy = std::max(max_iy, iy);
      }
    }
  }
  return any;
}

AncestryMap::Memory AncestryMap::MemoryUse() const {
  Memory m;
  m.nodes = live_nodes_;
  m.entries = entries_;
  m.observed_cells = observed_cells_;
  int64_t bytes = static_cast<int64_t>(
      tiles_.size() * sizeof(Tile) + directory_.capacity() * sizeof(int32_t) +
      (chunks_.size() << kMaxBlockLog2) * (sizeof(Entry) + 1) +
      window_index_.capacity() * 4 + free_bits_.capacity() * 8 +
      touched_.capacity() * 4 + slots_.capacity() * sizeof(Slot) +
      slot_states_.capacity() * sizeof(SlotState) +
      segments_.capacity() * sizeof(Segment) +
      nodes_.capacity() * sizeof(Node));
  for (const Node& node : nodes_) {
    bytes += static_cast<int64_t>(node.refs.capacity() * sizeof(Ref) +
                                  node.path.capacity() * sizeof(PathPose));
  }
  m.bytes = bytes;
  return m;
}

}  // namespace rfs::slam::internal
