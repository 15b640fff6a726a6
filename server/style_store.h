// The registered styles: prepared style banks in a memory cache with a byte budget and LRU
// eviction, backed by an optional directory so that they survive a restart.
//
// Ids are content addresses (StyleIdOf): registering the same motion twice stores it once.
// On disk each style is one safetensors file "<dir>/<id>.safetensors" (the bank's tensors,
// with the style's id and name in the metadata), written through a temporary file and a
// rename with a checksum over the tensors (tensor_file.h). So a crash mid-write leaves at
// worst a "*.tmp-<pid>" file, which the start-up scan skips, and a damaged file fails its
// checksum and is skipped with a warning: neither is ever served.
//
// Without a directory the cache is all there is: an evicted style is forgotten, and a
// client that gets NOT_FOUND registers it again (what the reference client does).
//
// The directory's size can be bounded (`store_bytes`): a registration that would take the
// styles' files past it is refused with RESOURCE_EXHAUSTED (nothing on disk is evicted to make
// room; DeleteStyle frees it). The new file is written, measured, and removed again when it
// does not fit, so the directory may pass the bound by one style file for that moment.
#pragma once

#include <cstddef>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "motionstyle/clip.h"
#include "motionstyle/model.h"
#include "motionstyle/style_bank.h"

namespace motionstyle::server {

class Metrics;

// A registered style: its bank and what people see of it. Shared and immutable, so a
// stream keeps using a style that is evicted or deleted while it runs.
struct StoredStyle {
  std::string id;
  std::string name;
  StyleBank bank;
};

// What ListStyles shows without loading banks from disk.
struct StyleSummary {
  std::string id;
  std::string name;
  int frames = 0;          // style clip frames at the model's rate
  double cadence = 0;      // steps per second, 0 when not a clear gait
  std::size_t memory_bytes = 0;
  std::size_t file_bytes = 0;  // its file in the directory, 0 without one
};

// True for strings of the form StyleIdOf (style_bank.h) returns.
bool IsStyleId(const std::string& id);

class StyleStore {
 public:
  // `directory` empty: memory only. Otherwise it is created when missing and scanned: every
  // "<id>.safetensors" that reads back (checksum, format) and was made with `model` is
  // listed; anything else is skipped with a warning naming the file and why. Banks are
  // loaded into the cache as they fit the budget. `store_bytes` bounds the directory's style
  // files (0: no bound; files already there count, even past it). `metrics` may be null.
  static absl::StatusOr<std::unique_ptr<StyleStore>> Open(const Model& model, std::string directory,
                                                          std::size_t cache_bytes, Metrics* metrics,
                                                          std::size_t store_bytes = 0);

  // Stores a style (replacing the name when the id is already known) and returns it. The
  // file is written before the call returns; INTERNAL when it cannot be, RESOURCE_EXHAUSTED
  // when a new style's file does not fit `store_bytes` (an id already stored always fits).
  absl::StatusOr<std::shared_ptr<const StoredStyle>> Put(std::string id, std::string name, StyleBank bank);

  // The style, from the cache or else from disk (a hit or a miss in the metrics); nullptr
  // when there is no such style (or its file no longer reads back: it is then dropped).
  std::shared_ptr<const StoredStyle> Get(const std::string& id);

  // The summary of one style or of all (sorted by id), without loading banks.
  std::optional<StyleSummary> Describe(const std::string& id) const;
  std::vector<StyleSummary> List() const;

  // Removes the style from the cache and the disk; false when there was no such style.
  bool Delete(const std::string& id);

  std::size_t cached_bytes() const;
  std::size_t disk_bytes() const;  // the styles' files in the directory
  std::size_t store_bytes() const { return store_bytes_; }
  const std::string& directory() const { return directory_; }

 private:
  StyleStore(const Model& model, std::string directory, std::size_t cache_bytes, std::size_t store_bytes,
             Metrics* metrics);

  struct CacheEntry {
    std::shared_ptr<const StoredStyle> style;
    std::list<std::string>::iterator lru;  // position in lru_ (front: most recent)
  };

  void Scan();
  std::string PathOf(const std::string& id) const;
  absl::Status Save(const StoredStyle& style) const;
  // Reads and checks one file; `expected_id` empty accepts any valid id (the scan).
  absl::StatusOr<std::shared_ptr<const StoredStyle>> Load(const std::string& path, const std::string& expected_id) const;
  // With mu_ held: caches `style` as the most recent and evicts past the budget.
  void InsertLocked(std::shared_ptr<const StoredStyle> style);
  void TouchLocked(CacheEntry& entry);
  void EvictLocked();
  void PublishBytesLocked() const;

  const Model& model_;
  const std::string directory_;
  const std::size_t cache_bytes_;
  const std::size_t store_bytes_;
  Metrics* const metrics_;

  mutable std::mutex mu_;
  std::map<std::string, StyleSummary> index_;  // every known style (cached or on disk)
  std::map<std::string, CacheEntry> cache_;
  std::list<std::string> lru_;
  std::size_t bytes_ = 0;
  std::size_t disk_bytes_ = 0;  // sum of index_'s file_bytes
};

}  // namespace motionstyle::server
