#include "server/tiles/tile_cache.h"

#include <atomic>
#include <fstream>
#include <random>
#include <sstream>
#include <system_error>

#include "storage/sha256.h"

namespace rfs::server::tiles {
namespace {

std::string ReadWhole(const std::filesystem::path& path, bool& found) {
  std::ifstream in(path, std::ios::binary);
  found = in.good();
  if (!found) return {};
  std::ostringstream s;
  s << in.rdbuf();
  found = !in.bad();
  return s.str();
}

// Writes to a temporary name and renames it, so that a reader never sees a
// partial tile. Not synced: after a crash a tile may be lost, never half
// there, and the cache may be deleted at any time anyway.
void WriteAtomically(const std::filesystem::path& path,
                     const std::string& bytes) {
  std::error_code ec;
  std::filesystem::create_directories(path.parent_path(), ec);
  if (ec) return;
  static std::atomic<uint64_t> counter{0};
  thread_local std::mt19937_64 rng{std::random_device{}()};
  const auto tmp = path.parent_path() /
                   ("." + path.filename().string() + "." +
                    std::to_string(rng()) + "." + std::to_string(++counter));
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out.good()) {
      std::filesystem::remove(tmp, ec);
      return;
    }
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) std::filesystem::remove(tmp, ec);
}

}  // namespace

TileCache::TileCache(TileCacheOptions options) : options_(std::move(options)) {}

std::string TileCache::ETagOf(const std::string& key) {
  return "\"" + storage::Sha256Hex(key).substr(0, 32) + "\"";
}

std::filesystem::path TileCache::DiskPath(const std::string& key_hash) const {
  return options_.disk_dir / key_hash.substr(0, 2) / (key_hash + ".png");
}

void TileCache::Insert(const std::string& key, const CachedTile& tile) {
  const uint64_t size = tile.png->size() + key.size() + 64;
  if (size > options_.memory_bytes) return;
  if (auto it = index_.find(key); it != index_.end()) {
    lru_.splice(lru_.begin(), lru_, it->second);
    return;
  }
  lru_.emplace_front(key, tile);
  index_[key] = lru_.begin();
  bytes_ += size;
  while (bytes_ > options_.memory_bytes && !lru_.empty()) {
    auto& last = lru_.back();
    bytes_ -= last.second.png->size() + last.first.size() + 64;
    index_.erase(last.first);
    lru_.pop_back();
  }
}

StatusOr<CachedTile> TileCache::Get(
    const std::string& key,
    const std::function<StatusOr<std::string>()>& render) {
  {
    std::lock_guard lock(mu_);
    auto it = index_.find(key);
    if (it != index_.end()) {
      lru_.splice(lru_.begin(), lru_, it->second);
      ++stats_.memory_hits;
      return it->second->second;
    }
  }
  const std::string hash = storage::Sha256Hex(key);
  CachedTile tile;
  tile.etag = "\"" + hash.substr(0, 32) + "\"";
  bool from_disk = false;
  if (!options_.disk_dir.empty()) {
    bool found = false;
    std::string bytes = ReadWhole(DiskPath(hash), found);
    if (found && !bytes.empty()) {
      tile.png = std::make_shared<const std::string>(std::move(bytes));
      from_disk = true;
    }
  }
  if (!from_disk) {
    RFS_ASSIGN_OR_RETURN(std::string bytes, render());
    tile.png = std::make_shared<const std::string>(std::move(bytes));
    if (!options_.disk_dir.empty()) WriteAtomically(DiskPath(hash), *tile.png);
  }
  std::lock_guard lock(mu_);
  if (from_disk) {
    ++stats_.disk_hits;
  } else {
    ++stats_.renders;
  }
  Insert(key, tile);
  return tile;
}

TileCacheStats TileCache::stats() const {
  std::lock_guard lock(mu_);
  TileCacheStats s = stats_;
  s.memory_bytes = static_cast<int64_t>(bytes_);
  s.entries = static_cast<int64_t>(lru_.size());
  return s;
}

}  // namespace rfs::server::tiles
