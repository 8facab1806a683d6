// A strict RFC 4180 CSV parser shared by every reader in common/data.
// Quoted fields may span lines and contain "" for a quote; CRLF and LF are
// both accepted. Every record and field remembers the physical line where it
// starts, so errors can name file, line and column. Nothing is skipped: a
// stray quote, an unterminated quoted field or a row of the wrong width is an
// error, never a silently dropped row.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/core/status.h"

namespace grace::data {

struct CsvRecord {
  std::vector<std::string> fields;
  std::vector<int> field_lines;  // 1-based line where each field starts
  int line = 0;                  // 1-based line where the record starts
};

// Parses CSV text. `name` (usually the file path) prefixes error messages:
// "name:12: column 3: unterminated quoted field". A final line break is
// optional; a UTF-8 byte order mark at the start is ignored.
StatusOr<std::vector<CsvRecord>> ParseCsv(std::string_view text, std::string_view name);

// A CSV file with a header row. Every data row has exactly header.size()
// fields (checked when read).
struct CsvTable {
  std::string name;  // file path, for messages
  std::vector<std::string> header;
  std::vector<CsvRecord> rows;

  // 0-based column of a header name, or nullopt.
  std::optional<int> Column(std::string_view header_name) const;
  // Like Column but an error "name: missing column 'x'" when absent.
  StatusOr<int> RequireColumn(std::string_view header_name) const;
  // "name:LINE: column 'HEADER' (COL1)" for row/col (col 0-based; printed 1-based).
  std::string Where(const CsvRecord& row, int col) const;
  // INVALID_ARGUMENT "Where(row,col): 'VALUE' WHAT".
  Status CellError(const CsvRecord& row, int col, std::string_view what) const;
  // Parses a finite double; errors name line and column ("'abc' is not a
  // number", "'nan' is not a finite number").
  StatusOr<double> Number(const CsvRecord& row, int col) const;
};

StatusOr<CsvTable> CsvTableFromText(std::string_view text, std::string name);
StatusOr<CsvTable> ReadCsvFile(const std::string& path);

// Whole file as bytes; NOT_FOUND / DATA_LOSS naming the path.
StatusOr<std::string> ReadFileToString(const std::string& path);
// Writes atomically enough for tools (temp file + rename).
Status WriteStringToFile(const std::string& path, std::string_view content);

// Quotes a field when it contains a comma, quote, CR or LF (RFC 4180).
std::string CsvQuote(std::string_view field);
// Joins quoted fields with commas and appends "\n".
std::string CsvLine(std::span<const std::string> fields);

// Strict number parsing (std::from_chars: no spaces, no '+'). Returns
// nullopt when `text` is not entirely a number. NaN/inf are returned as
// parsed so callers can name them.
std::optional<double> ParseDouble(std::string_view text);
// Shortest text that reads back to exactly the same double (std::to_chars).
std::string FormatDouble(double v);

}  // namespace grace::data
