#include "motionstyle/tensor_file.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "motionstyle/durable_file.h"
#include "motionstyle/fnv1a.h"
#include "motionstyle/read_file.h"

#include "absl/strings/str_cat.h"

namespace motionstyle {
namespace {

using nlohmann::json;

constexpr std::uint64_t kMaxHeaderBytes = 64 << 20;

std::size_t DTypeSize(DType d) { return d == DType::kF32 ? 4 : 8; }
const char* DTypeName(DType d) { return d == DType::kF32 ? "F32" : "F64"; }

std::uint64_t Checksum(const std::string& bytes, std::size_t begin) {
  Fnv1a h(Fnv1a::kFileBasis);
  h.AddBytes(std::string_view(bytes).substr(begin));
  return h.value();
}

std::string Hex(std::uint64_t v) {
  char buffer[17];
  std::snprintf(buffer, sizeof buffer, "%016llx", static_cast<unsigned long long>(v));
  return buffer;
}

// The file's bytes after the header: every tensor in name order (safetensors has no holes).
void AppendTensorBytes(const Tensor& t, std::string* out) {
  for (double v : t.values) {
    if (t.dtype == DType::kF32) {
      const float f = static_cast<float>(v);
      out->append(reinterpret_cast<const char*>(&f), 4);
    } else {
      out->append(reinterpret_cast<const char*>(&v), 8);
    }
  }
}

}  // namespace

std::int64_t Tensor::num_elements() const {
  std::int64_t n = 1;
  for (auto d : shape) n *= d;
  return n;
}

absl::Status WriteTensorFile(const TensorFile& file, const std::string& path) {
  static_assert(sizeof(float) == 4 && sizeof(double) == 8);
  std::string data;
  json header = json::object();
  for (const auto& [name, tensor] : file.tensors) {
    if (static_cast<std::int64_t>(tensor.values.size()) != tensor.num_elements())
      return absl::InternalError(absl::StrCat("tensor '", name, "': ", tensor.values.size(),
                                              " values for shape of ", tensor.num_elements()));
    const std::size_t begin = data.size();
    AppendTensorBytes(tensor, &data);
    header[name] = {{"dtype", DTypeName(tensor.dtype)}, {"shape", tensor.shape}, {"data_offsets", {begin, data.size()}}};
  }
  json metadata = file.metadata;
  metadata["checksum"] = Hex(Checksum(data, 0));
  header["__metadata__"] = metadata;
  std::string text = header.dump();
  text.append((8 - text.size() % 8) % 8, ' ');  // the spec pads the header to 8 bytes
  const std::uint64_t length = text.size();

  std::string bytes(reinterpret_cast<const char*>(&length), 8);
  bytes += text;
  bytes += data;
  return WriteFileDurably(path, bytes);
}

absl::StatusOr<TensorFile> ReadTensorFile(const std::string& path) {
  absl::StatusOr<std::string> read = ReadWholeFile(path);
  if (!read.ok()) return read.status();
  const std::string& bytes = *read;
  auto fail = [&](const std::string& what) { return absl::InvalidArgumentError(absl::StrCat(path, ": ", what)); };
  if (bytes.size() < 8) return fail(absl::StrCat("truncated: expected at least 8 bytes, got ", bytes.size()));
  std::uint64_t header_length;
  std::memcpy(&header_length, bytes.data(), 8);
  if (header_length > kMaxHeaderBytes) return fail(absl::StrCat("header length ", header_length, " is not plausible"));
  if (8 + header_length > bytes.size())
    return fail(absl::StrCat("truncated: header needs ", 8 + header_length, " bytes, file has ", bytes.size()));
  const json header = json::parse(bytes.begin() + 8, bytes.begin() + 8 + header_length, nullptr, false);
  if (header.is_discarded() || !header.is_object()) return fail("header is not a JSON object");
  const std::size_t data_begin = 8 + header_length;
  const std::size_t data_size = bytes.size() - data_begin;

  TensorFile file;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> ranges;
  for (const auto& [name, entry] : header.items()) {
    if (name == "__metadata__") {
      if (!entry.is_object()) return fail("__metadata__ is not an object");
      for (const auto& [key, value] : entry.items()) {
        if (!value.is_string()) return fail(absl::StrCat("metadata '", key, "' is not a string"));
        file.metadata[key] = value.get<std::string>();
      }
      continue;
    }
    const std::string where = absl::StrCat("tensor '", name, "': ");
    if (!entry.is_object() || !entry.contains("dtype") || !entry.contains("shape") || !entry.contains("data_offsets"))
      return fail(where + "expected dtype, shape and data_offsets");
    Tensor t;
    const json& dtype = entry["dtype"];
    if (dtype == "F32") t.dtype = DType::kF32;
    else if (dtype == "F64") t.dtype = DType::kF64;
    else return fail(absl::StrCat(where, "expected dtype F32 or F64, got ", dtype.dump()));
    std::uint64_t elements = 1;
    for (const json& d : entry["shape"]) {
      if (!d.is_number_unsigned() || d.get<std::uint64_t>() > (1ull << 32))
        return fail(absl::StrCat(where, "bad shape ", entry["shape"].dump()));
      t.shape.push_back(d.get<std::int64_t>());
      elements *= d.get<std::uint64_t>();
      if (elements > (1ull << 34)) return fail(absl::StrCat(where, "shape too large"));
    }
    const json& offsets = entry["data_offsets"];
    if (!offsets.is_array() || offsets.size() != 2 || !offsets[0].is_number_unsigned() || !offsets[1].is_number_unsigned())
      return fail(where + "expected data_offsets [begin, end]");
    const std::uint64_t begin = offsets[0], end = offsets[1];
    if (begin > end || end > data_size)
      return fail(absl::StrCat(where, "bytes ", begin, "..", end, " are outside the ", data_size,
                               " bytes of data (truncated file?)"));
    if (end - begin != elements * DTypeSize(t.dtype))
      return fail(absl::StrCat(where, "expected ", elements * DTypeSize(t.dtype), " bytes for shape ",
                               entry["shape"].dump(), ", got ", end - begin));
    ranges.emplace_back(begin, end);
    t.values.resize(elements);
    const char* p = bytes.data() + data_begin + begin;
    for (std::uint64_t i = 0; i < elements; ++i) {
      if (t.dtype == DType::kF32) {
        float f;
        std::memcpy(&f, p + 4 * i, 4);
        t.values[i] = f;
      } else {
        std::memcpy(&t.values[i], p + 8 * i, 8);
      }
      if (!std::isfinite(t.values[i])) return fail(absl::StrCat(where, "value ", i, " is not finite"));
    }
    file.tensors[name] = std::move(t);
  }
  std::sort(ranges.begin(), ranges.end());
  std::uint64_t covered = 0;
  for (const auto& [begin, end] : ranges) {
    if (begin != covered) return fail(absl::StrCat("tensor bytes overlap or leave a gap at byte ", covered));
    covered = end;
  }
  if (covered != data_size)
    return fail(absl::StrCat("expected ", covered, " bytes of tensor data, got ", data_size));
  if (auto it = file.metadata.find("checksum"); it != file.metadata.end()) {
    const std::string actual = Hex(Checksum(bytes, data_begin));
    if (it->second != actual)
      return fail(absl::StrCat("checksum mismatch: expected ", it->second, ", got ", actual, " (corrupt file)"));
  }
  return file;
}

}  // namespace motionstyle
