// Named tensors plus string metadata in one file, in the safetensors layout: an 8-byte
// little-endian header length, a JSON header ({"name": {"dtype", "shape", "data_offsets"}},
// "__metadata__": {string: string}), then the raw little-endian tensor bytes. Python's
// `safetensors` package reads and writes these files too.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace motionstyle {

enum class DType { kF32, kF64 };

struct Tensor {
  DType dtype = DType::kF32;
  std::vector<std::int64_t> shape;
  std::vector<double> values;  // row-major; stored as `dtype` in the file

  std::int64_t num_elements() const;
};

struct TensorFile {
  std::map<std::string, Tensor> tensors;
  std::map<std::string, std::string> metadata;
};

// Writes durably (durable_file.h: a crash leaves the old file or the new one). Adds metadata "checksum": the FNV-1a
// 64-bit hash of the tensor bytes, which ReadTensorFile checks.
absl::Status WriteTensorFile(const TensorFile& file, const std::string& path);

// Reads and validates: the header length, the JSON, every tensor's dtype, shape and byte
// range (in bounds, no overlap, no gap, size = elements x dtype size), the checksum, and that
// every value is finite. Errors name the path and what is wrong (a truncated file says how
// many bytes were expected and found).
absl::StatusOr<TensorFile> ReadTensorFile(const std::string& path);

}  // namespace motionstyle
