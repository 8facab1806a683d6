#include "common/ml/nn/tensor_io.h"

#include <bit>
#include <cmath>
#include <cstring>

namespace grace::ml::nn {

namespace {
constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
static_assert(std::endian::native == std::endian::little, "artifact weights assume little endian");
}  // namespace

std::string Base64Encode(const unsigned char* data, size_t size) {
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  for (size_t i = 0; i < size; i += 3) {
    uint32_t v = static_cast<uint32_t>(data[i]) << 16;
    if (i + 1 < size) v |= static_cast<uint32_t>(data[i + 1]) << 8;
    if (i + 2 < size) v |= data[i + 2];
    out.push_back(kAlphabet[(v >> 18) & 63]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out.push_back(i + 1 < size ? kAlphabet[(v >> 6) & 63] : '=');
    out.push_back(i + 2 < size ? kAlphabet[v & 63] : '=');
  }
  return out;
}

StatusOr<std::vector<unsigned char>> Base64Decode(const std::string& text) {
  int table[256];
  std::fill(std::begin(table), std::end(table), -1);
  for (int i = 0; i < 64; ++i) table[static_cast<unsigned char>(kAlphabet[i])] = i;
  if (text.size() % 4 != 0) return DataLoss("base64 length " + std::to_string(text.size()) + " is not a multiple of 4");
  std::vector<unsigned char> out;
  out.reserve(text.size() / 4 * 3);
  for (size_t i = 0; i < text.size(); i += 4) {
    uint32_t v = 0;
    int pad = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = text[i + k];
      if (c == '=') {
        ++pad;
        v <<= 6;
        continue;
      }
      const int d = table[static_cast<unsigned char>(c)];
      if (d < 0 || pad > 0) return DataLoss("invalid base64 character at offset " + std::to_string(i + k));
      v = (v << 6) | static_cast<uint32_t>(d);
    }
    out.push_back(static_cast<unsigned char>(v >> 16));
    if (pad < 2) out.push_back(static_cast<unsigned char>(v >> 8));
    if (pad < 1) out.push_back(static_cast<unsigned char>(v));
  }
  return out;
}

nlohmann::json TensorToJson(const std::string& name, const float* col_major, int rows, int cols) {
  std::vector<float> row_major(static_cast<size_t>(rows) * cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) row_major[static_cast<size_t>(r) * cols + c] = col_major[static_cast<size_t>(c) * rows + r];
  return {{"name", name},
          {"shape", {rows, cols}},
          {"data", Base64Encode(reinterpret_cast<const unsigned char*>(row_major.data()),
                                row_major.size() * sizeof(float))}};
}

Status TensorFromJson(const nlohmann::json& j, const std::string& name, float* col_major, int rows, int cols) {
  // Every type is checked before it is read: nlohmann's get<> throws on a
  // mismatch, and an artifact is input (a bad file must be a Status, never
  // an abort of the serving process).
  if (!j.is_object() || !j.contains("shape") || !j.contains("data"))
    return DataLoss("tensor '" + name + "': missing shape or data");
  const auto& shape = j["shape"];
  const auto is_dim = [](const nlohmann::json& d) { return d.is_number_integer() || d.is_number_unsigned(); };
  if (!shape.is_array() || shape.size() != 2 || !is_dim(shape[0]) || !is_dim(shape[1]) ||
      shape[0].get<int64_t>() != rows || shape[1].get<int64_t>() != cols)
    return DataLoss("tensor '" + name + "': shape " + shape.dump() + ", expected [" + std::to_string(rows) + "," +
                    std::to_string(cols) + "]");
  if (!j["data"].is_string()) return DataLoss("tensor '" + name + "': data is " + j["data"].type_name() + ", expected a base64 string");
  auto bytes = Base64Decode(j["data"].get<std::string>());
  if (!bytes.ok()) return bytes.status().WithContext("tensor '" + name + "'");
  const size_t n = static_cast<size_t>(rows) * cols;
  if (bytes->size() != n * sizeof(float))
    return DataLoss("tensor '" + name + "': " + std::to_string(bytes->size()) + " bytes, expected " +
                    std::to_string(n * sizeof(float)));
  std::vector<float> row_major(n);
  std::memcpy(row_major.data(), bytes->data(), bytes->size());
  for (size_t i = 0; i < n; ++i) {
    // A NaN or infinite weight would make every answer NaN.
    if (!std::isfinite(row_major[i]))
      return DataLoss("tensor '" + name + "': element " + std::to_string(i) + " is " + std::to_string(row_major[i]) +
                      " (weights must be finite)");
  }
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) col_major[static_cast<size_t>(c) * rows + r] = row_major[static_cast<size_t>(r) * cols + c];
  return Status::Ok();
}

}  // namespace grace::ml::nn
