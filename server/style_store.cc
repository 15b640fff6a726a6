#include "style_store.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <system_error>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "metrics.h"
#include "motionstyle/tensor_file.h"
#include "logging.h"

namespace motionstyle::server {
namespace {

namespace fs = std::filesystem;

constexpr char kExtension[] = ".safetensors";

StyleSummary SummaryOf(const StoredStyle& style) {
  return {style.id, style.name, style.bank.clip_frames, style.bank.cadence, style.bank.MemoryBytes()};
}

}  // namespace

bool IsStyleId(const std::string& id) {
  if (id.size() != 20 || id.compare(0, 4, "sty_") != 0) return false;
  for (std::size_t i = 4; i < id.size(); ++i)
    if (!std::isxdigit(static_cast<unsigned char>(id[i])) || std::isupper(static_cast<unsigned char>(id[i]))) return false;
  return true;
}

StyleStore::StyleStore(const Model& model, std::string directory, std::size_t cache_bytes, std::size_t store_bytes,
                       Metrics* metrics)
    : model_(model),
      directory_(std::move(directory)),
      cache_bytes_(cache_bytes),
      store_bytes_(store_bytes),
      metrics_(metrics) {}

absl::StatusOr<std::unique_ptr<StyleStore>> StyleStore::Open(const Model& model, std::string directory,
                                                             std::size_t cache_bytes, Metrics* metrics,
                                                             std::size_t store_bytes) {
  if (!directory.empty()) {
    std::error_code ec;
    fs::create_directories(directory, ec);
    if (ec || !fs::is_directory(directory))
      return absl::FailedPreconditionError(
          absl::StrCat("style store '", directory, "' is not a usable directory: ", ec.message()));
  }
  std::unique_ptr<StyleStore> store(new StyleStore(model, std::move(directory), cache_bytes, store_bytes, metrics));
  if (!store->directory_.empty()) store->Scan();
  return store;
}

std::string StyleStore::PathOf(const std::string& id) const { return (fs::path(directory_) / (id + kExtension)).string(); }

void StyleStore::Scan() {
  std::error_code ec;
  std::vector<fs::path> files;
  for (const fs::directory_entry& entry : fs::directory_iterator(directory_, ec))
    if (entry.is_regular_file()) files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  for (const fs::path& path : files) {
    const std::string file = path.filename().string(), stem = path.stem().string();
    if (path.extension() != kExtension || !IsStyleId(stem)) {
      // Leftover temporaries of an interrupted write end in ".tmp-<pid>-<n>".
      LogEvent(spdlog::level::warn, "style store: skipping a file that is not <style id>.safetensors",
               {Field("file", path.string())});
      continue;
    }
    auto style = Load(path.string(), stem);
    if (!style.ok()) {
      LogEvent(spdlog::level::warn, "style store: skipping a file that does not read back",
               {Field("file", path.string()), Field("error", std::string(style.status().message()))});
      continue;
    }
    std::lock_guard<std::mutex> lock(mu_);
    StyleSummary summary = SummaryOf(**style);
    summary.file_bytes = static_cast<std::size_t>(fs::file_size(path, ec));
    if (ec) summary.file_bytes = 0;
    disk_bytes_ += summary.file_bytes;
    index_[stem] = summary;
    if (bytes_ + (*style)->bank.MemoryBytes() <= cache_bytes_) InsertLocked(*std::move(style));
  }
  LogEvent(spdlog::level::info, "style store opened",
           {Field("directory", directory_), Field("styles", static_cast<double>(index_.size())),
            Field("cached", static_cast<double>(cache_.size())), Field("cached_bytes", static_cast<double>(bytes_))});
}

absl::Status StyleStore::Save(const StoredStyle& style) const {
  TensorFile file = StyleBankToTensorFile(style.bank);
  file.metadata["style_id"] = style.id;
  file.metadata["style_name"] = style.name;
  return WriteTensorFile(file, PathOf(style.id));
}

absl::StatusOr<std::shared_ptr<const StoredStyle>> StyleStore::Load(const std::string& path,
                                                                   const std::string& expected_id) const {
  auto file = ReadTensorFile(path);
  if (!file.ok()) return file.status();
  auto bank = StyleBankFromTensorFile(*file, path);
  if (!bank.ok()) return bank.status();
  if (bank->model_id != model_.id)
    return absl::FailedPreconditionError(
        absl::StrCat("made with model ", bank->model_id, ", the server runs model ", model_.id));
  auto id = file->metadata.find("style_id");
  if (id == file->metadata.end() || id->second != expected_id)
    return absl::DataLossError(absl::StrCat("its style_id metadata does not match the file name"));
  auto style = std::make_shared<StoredStyle>();
  style->id = expected_id;
  if (auto name = file->metadata.find("style_name"); name != file->metadata.end()) style->name = name->second;
  style->bank = *std::move(bank);
  return std::shared_ptr<const StoredStyle>(std::move(style));
}

absl::StatusOr<std::shared_ptr<const StoredStyle>> StyleStore::Put(std::string id, std::string name, StyleBank bank) {
  auto style = std::make_shared<StoredStyle>();
  style->id = std::move(id);
  style->name = std::move(name);
  style->bank = std::move(bank);
  StyleSummary summary = SummaryOf(*style);
  // Written before it is listed: a style that is listed is on disk.
  if (!directory_.empty()) {
    if (absl::Status saved = Save(*style); !saved.ok())
      return absl::InternalError(absl::StrCat("cannot store style ", style->id, ": ", saved.message()));
    std::error_code ec;
    summary.file_bytes = static_cast<std::size_t>(fs::file_size(PathOf(style->id), ec));
    if (ec) return absl::InternalError(absl::StrCat("cannot size the file of style ", style->id, ": ", ec.message()));
  }
  std::lock_guard<std::mutex> lock(mu_);
  auto known = index_.find(style->id);
  const std::size_t replaced = known == index_.end() ? 0 : known->second.file_bytes;
  if (known == index_.end() && store_bytes_ > 0 && disk_bytes_ + summary.file_bytes > store_bytes_) {
    std::error_code ec;
    fs::remove(PathOf(style->id), ec);
    return absl::ResourceExhaustedError(absl::StrCat(
        "the style store is full: its files take ", disk_bytes_, " of ", store_bytes_, " bytes (--store-bytes) and ",
        style->id, " needs ", summary.file_bytes, "; delete styles (DeleteStyle) or raise --store-bytes"));
  }
  disk_bytes_ += summary.file_bytes - replaced;
  index_[style->id] = summary;
  InsertLocked(style);
  return std::shared_ptr<const StoredStyle>(style);
}

std::shared_ptr<const StoredStyle> StyleStore::Get(const std::string& id) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (auto it = cache_.find(id); it != cache_.end()) {
      TouchLocked(it->second);
      if (metrics_ != nullptr) metrics_->CacheHit();
      return it->second.style;
    }
    if (metrics_ != nullptr) metrics_->CacheMiss();
    if (directory_.empty() || index_.count(id) == 0) return nullptr;
  }
  // Loaded without the lock: other requests go on while the file is read.
  auto style = Load(PathOf(id), id);
  std::lock_guard<std::mutex> lock(mu_);
  if (!style.ok()) {
    LogEvent(spdlog::level::warn, "style store: dropping a style whose file no longer reads back",
             {Field("style_id", id), Field("error", std::string(style.status().message()))});
    if (auto known = index_.find(id); known != index_.end()) {
      disk_bytes_ -= known->second.file_bytes;
      index_.erase(known);
    }
    return nullptr;
  }
  if (index_.count(id) == 0) return nullptr;  // deleted meanwhile
  if (auto it = cache_.find(id); it != cache_.end()) return it->second.style;  // loaded meanwhile
  InsertLocked(*style);
  return *style;
}

std::optional<StyleSummary> StyleStore::Describe(const std::string& id) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = index_.find(id);
  if (it == index_.end()) return std::nullopt;
  return it->second;
}

std::vector<StyleSummary> StyleStore::List() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<StyleSummary> out;
  for (const auto& [id, summary] : index_) out.push_back(summary);
  return out;
}

bool StyleStore::Delete(const std::string& id) {
  std::lock_guard<std::mutex> lock(mu_);
  auto known = index_.find(id);
  if (known == index_.end()) return false;
  disk_bytes_ -= known->second.file_bytes;
  index_.erase(known);
  if (auto it = cache_.find(id); it != cache_.end()) {
    bytes_ -= it->second.style->bank.MemoryBytes();
    lru_.erase(it->second.lru);
    cache_.erase(it);
    PublishBytesLocked();
  }
  if (!directory_.empty()) {
    std::error_code ec;
    fs::remove(PathOf(id), ec);
    if (ec) LogEvent(spdlog::level::warn, "style store: cannot remove a file", {Field("file", PathOf(id)), Field("error", ec.message())});
  }
  return true;
}

std::size_t StyleStore::cached_bytes() const {
  std::lock_guard<std::mutex> lock(mu_);
  return bytes_;
}

std::size_t StyleStore::disk_bytes() const {
  std::lock_guard<std::mutex> lock(mu_);
  return disk_bytes_;
}

void StyleStore::InsertLocked(std::shared_ptr<const StoredStyle> style) {
  const std::string id = style->id;
  if (auto it = cache_.find(id); it != cache_.end()) {
    bytes_ -= it->second.style->bank.MemoryBytes();
    lru_.erase(it->second.lru);
    cache_.erase(it);
  }
  bytes_ += style->bank.MemoryBytes();
  lru_.push_front(id);
  cache_[id] = CacheEntry{std::move(style), lru_.begin()};
  EvictLocked();
  PublishBytesLocked();
}

void StyleStore::TouchLocked(CacheEntry& entry) { lru_.splice(lru_.begin(), lru_, entry.lru); }

void StyleStore::EvictLocked() {
  // The most recent style stays even when it alone is over the budget: it is in use.
  while (bytes_ > cache_bytes_ && lru_.size() > 1) {
    const std::string id = lru_.back();
    lru_.pop_back();
    auto it = cache_.find(id);
    bytes_ -= it->second.style->bank.MemoryBytes();
    cache_.erase(it);
    // Without a disk behind the cache an evicted style is gone.
    if (directory_.empty()) index_.erase(id);
    LogEvent(spdlog::level::debug, "style store: evicted", {Field("style_id", id)});
  }
}

void StyleStore::PublishBytesLocked() const {
  if (metrics_ != nullptr) metrics_->SetCacheBytes(bytes_, cache_.size());
}

}  // namespace motionstyle::server
