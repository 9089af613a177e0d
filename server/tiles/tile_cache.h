#ifndef RFS_SERVER_TILES_TILE_CACHE_H_
#define RFS_SERVER_TILES_TILE_CACHE_H_

#include <cstdint>
#include <filesystem>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>

#include "core/status.h"

namespace rfs::server::tiles {

// A rendered tile: its PNG bytes and their ETag (quoted, as sent).
struct CachedTile {
  std::shared_ptr<const std::string> png;
  std::string etag;
};

struct TileCacheOptions {
  // Bytes of PNG kept in memory; least recently used tiles go first. A
  // typical occupancy tile is 1-3 KB (flat areas deflate well), a heatmap
  // tile 2-10 KB, so 64 MiB holds tens of thousands.
  uint64_t memory_bytes = 64ull << 20;
  // Where tiles are also written (DATA/cache/tiles); empty: memory only.
  // Files are named by the SHA-256 of the tile's key, which carries the
  // version of what it was rendered from, so a file is never stale: a new
  // version renders under another name. Nothing deletes old files; removing
  // the directory at any time is safe.
  std::filesystem::path disk_dir;
};

// What a tile cache did, for tests and the benchmark.
struct TileCacheStats {
  int64_t memory_hits = 0;
  int64_t disk_hits = 0;
  int64_t renders = 0;
  int64_t memory_bytes = 0;
  int64_t entries = 0;
};

// Rendered tiles by key (a string naming the layer, its version and z/x/y):
// memory LRU first, then the disk, then `render`. Thread-safe; two threads
// missing the same key may both render it (the same bytes).
class TileCache {
 public:
  explicit TileCache(TileCacheOptions options);

  // The tile for `key`, rendering it with `render` (PNG bytes) on a miss.
  // A disk write that fails is logged by nobody and ignored: the cache is an
  // optimisation. Errors of `render` are returned.
  StatusOr<CachedTile> Get(
      const std::string& key,
      const std::function<StatusOr<std::string>()>& render);
  // The ETag the tile of `key` has (without rendering it): the first 32 hex
  // digits of the SHA-256 of the key, quoted. Rendering is deterministic, so
  // the key determines the bytes.
  static std::string ETagOf(const std::string& key);

  TileCacheStats stats() const;

 private:
  void Insert(const std::string& key, const CachedTile& tile);
  std::filesystem::path DiskPath(const std::string& key_hash) const;

  const TileCacheOptions options_;
  mutable std::mutex mu_;
  std::list<std::pair<std::string, CachedTile>> lru_;  // Front: most recent.
  std::unordered_map<std::string, decltype(lru_)::iterator> index_;
  uint64_t bytes_ = 0;
  TileCacheStats stats_;
};

// A small LRU of shared immutable objects by key (parsed grids, heatmap
// renderers), so that a burst of tile requests parses a map once. Thread-safe.
template <typename T>
class ObjectLru {
 public:
  explicit ObjectLru(size_t capacity) : capacity_(capacity) {}

  std::shared_ptr<const T> Find(const std::string& key) {
    std::lock_guard lock(mu_);
    auto it = index_.find(key);
    if (it == index_.end()) return nullptr;
    items_.splice(items_.begin(), items_, it->second);
    return it->second->second;
  }
  void Put(const std::string& key, std::shared_ptr<const T> value) {
    std::lock_guard lock(mu_);
    if (auto it = index_.find(key); it != index_.end()) {
      items_.erase(it->second);
      index_.erase(it);
    }
    items_.emplace_front(key, std::move(value));
    index_[key] = items_.begin();
    while (items_.size() > capacity_) {
      index_.erase(items_.back().first);
      items_.pop_back();
    }
  }

 private:
  const size_t capacity_;
  std::mutex mu_;
  std::list<std::pair<std::string, std::shared_ptr<const T>>> items_;
  std::unordered_map<
      std::string,
      typename std::list<
          std::pair<std::string, std::shared_ptr<const T>>>::iterator>
      index_;
};

}  // namespace rfs::server::tiles

#endif  // RFS_SERVER_TILES_TILE_CACHE_H_
