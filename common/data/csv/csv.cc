#include "common/data/csv/csv.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace grace::data {
namespace {

std::string Prefix(std::string_view name, int line) { return std::string(name) + ":" + std::to_string(line) + ": "; }

}  // namespace

StatusOr<std::vector<CsvRecord>> ParseCsv(std::string_view text, std::string_view name) {
  if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  std::vector<CsvRecord> records;
  const size_t n = text.size();
  size_t i = 0;
  int line = 1;
  while (i < n) {
    CsvRecord rec;
    rec.line = line;
    bool end_of_record = false;
    while (!end_of_record) {
      std::string field;
      const int field_line = line;
      const int column = static_cast<int>(rec.fields.size()) + 1;
      if (i < n && text[i] == '"') {
        ++i;
        bool closed = false;
        while (i < n) {
          const char c = text[i];
          if (c == '"') {
            if (i + 1 < n && text[i + 1] == '"') {
              field.push_back('"');
              i += 2;
              continue;
            }
            ++i;
            closed = true;
            break;
          }
          if (c == '\n') ++line;
          field.push_back(c);
          ++i;
        }
        if (!closed) {
          return InvalidArgument(Prefix(name, field_line) + "column " + std::to_string(column) +
                                 ": quoted field is never closed");
        }
        if (i < n && text[i] != ',' && text[i] != '\n' && text[i] != '\r') {
          return InvalidArgument(Prefix(name, line) + "column " + std::to_string(column) +
                                 ": unexpected character '" + std::string(1, text[i]) +
                                 "' after closing quote");
        }
      } else {
        while (i < n && text[i] != ',' && text[i] != '\n' && text[i] != '\r') {
          if (text[i] == '"') {
            return InvalidArgument(Prefix(name, line) + "column " + std::to_string(column) +
                                   ": quote inside an unquoted field");
          }
          field.push_back(text[i]);
          ++i;
        }
      }
      rec.fields.push_back(std::move(field));
      rec.field_lines.push_back(field_line);
      if (i >= n) {
        end_of_record = true;
      } else if (text[i] == ',') {
        ++i;
      } else {  // line break
        if (text[i] == '\r') {
          ++i;
          if (i < n && text[i] == '\n') ++i;
        } else {
          ++i;
        }
        ++line;
        end_of_record = true;
      }
    }
    records.push_back(std::move(rec));
  }
  return records;
}

std::optional<int> CsvTable::Column(std::string_view header_name) const {
  for (size_t c = 0; c < header.size(); ++c) {
    if (header[c] == header_name) return static_cast<int>(c);
  }
  return std::nullopt;
}

StatusOr<int> CsvTable::RequireColumn(std::string_view header_name) const {
  if (auto c = Column(header_name)) return *c;
  return InvalidArgument(name + ":1: missing column '" + std::string(header_name) + "'");
}

std::string CsvTable::Where(const CsvRecord& row, int col) const {
  const int line = col >= 0 && col < static_cast<int>(row.field_lines.size()) ? row.field_lines[col] : row.line;
  const std::string header_name = col >= 0 && col < static_cast<int>(header.size()) ? header[col] : "?";
  return name + ":" + std::to_string(line) + ": column '" + header_name + "' (" + std::to_string(col + 1) + ")";
}

Status CsvTable::CellError(const CsvRecord& row, int col, std::string_view what) const {
  const std::string value = col >= 0 && col < static_cast<int>(row.fields.size()) ? row.fields[col] : "";
  return InvalidArgument(Where(row, col) + ": '" + value + "' " + std::string(what));
}

StatusOr<double> CsvTable::Number(const CsvRecord& row, int col) const {
  const auto v = ParseDouble(row.fields[col]);
  if (!v) return CellError(row, col, "is not a number");
  if (!std::isfinite(*v)) return CellError(row, col, "is not a finite number");
  return *v;
}

StatusOr<CsvTable> CsvTableFromText(std::string_view text, std::string name) {
  GRACE_ASSIGN_OR_RETURN(auto records, ParseCsv(text, name));
  if (records.empty()) return InvalidArgument(name + ": empty file, expected a header row");
  CsvTable table;
  table.name = std::move(name);
  table.header = std::move(records[0].fields);
  for (size_t c = 0; c < table.header.size(); ++c) {
    for (size_t d = 0; d < c; ++d) {
      if (table.header[c] == table.header[d]) {
        return InvalidArgument(table.name + ":1: column '" + table.header[c] + "' appears twice (" +
                               std::to_string(d + 1) + " and " + std::to_string(c + 1) + ")");
      }
    }
  }
  table.rows.reserve(records.size() - 1);
  for (size_t r = 1; r < records.size(); ++r) {
    CsvRecord& rec = records[r];
    if (rec.fields.size() != table.header.size()) {
      const bool blank = rec.fields.size() == 1 && rec.fields[0].empty();
      return InvalidArgument(table.name + ":" + std::to_string(rec.line) + ": " +
                             (blank ? std::string("blank line") : "row has " + std::to_string(rec.fields.size()) + " fields") +
                             ", expected " + std::to_string(table.header.size()) +
                             (rec.fields.size() < table.header.size()
                                  ? " (short row: column '" + table.header[rec.fields.size()] + "' (" +
                                        std::to_string(rec.fields.size() + 1) + ") is missing)"
                                  : " (long row)"));
    }
    table.rows.push_back(std::move(rec));
  }
  return table;
}

StatusOr<std::string> ReadFileToString(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound("cannot open '" + path + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return DataLoss("error reading '" + path + "'");
  return ss.str();
}

Status WriteStringToFile(const std::string& path, std::string_view content) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return NotFound("cannot create '" + tmp + "'");
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.flush();
    if (!out) return DataLoss("error writing '" + tmp + "'");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) return DataLoss("cannot rename '" + tmp + "' to '" + path + "'");
  return Status::Ok();
}

StatusOr<CsvTable> ReadCsvFile(const std::string& path) {
  GRACE_ASSIGN_OR_RETURN(auto text, ReadFileToString(path));
  return CsvTableFromText(text, path);
}

std::string CsvQuote(std::string_view field) {
  if (field.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(field);
  std::string out = "\"";
  for (char c : field) {
    if (c == '"') out.push_back('"');
    out.push_back(c);
  }
  out.push_back('"');
  return out;
}

std::string CsvLine(std::span<const std::string> fields) {
  std::string out;
  for (size_t i = 0; i < fields.size(); ++i) {
    if (i) out.push_back(',');
    out += CsvQuote(fields[i]);
  }
  out.push_back('\n');
  return out;
}

std::optional<double> ParseDouble(std::string_view text) {
  if (text.empty()) return std::nullopt;
  double v = 0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (ec == std::errc::result_out_of_range) return std::nullopt;
  if (ec != std::errc() || ptr != end) return std::nullopt;
  return v;
}

std::string FormatDouble(double v) {
  char buf[64];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), v);
  if (ec != std::errc()) return "nan";
  return std::string(buf, ptr);
}

}  // namespace grace::data
