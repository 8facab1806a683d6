// Reader for the public MANNERS-DB CSV layout (not_normallized.csv and the
// min-max normalised data_test.csv): one row per annotator, `Stamp` = scene
// id, 29 feature columns, 8 score columns. Columns are matched by header
// name, not position.
#pragma once

#include <string>
#include <vector>

#include "common/data/csv/csv.h"
#include "common/data/dataset.h"

namespace grace::data {

// Reads a MANNERS-DB CSV file. Scenes are unique by Stamp in order of first
// appearance (Scene::id = the Stamp text); each row is one Annotation with 8
// scores. The file counts as normalised (Dataset::normalized) when every
// feature value of every row is in [0, 1] and no distance/direction holds
// the 50 / 1000 "absent" sentinel; raw files (which always have sentinels
// and degrees > 1) are validated with core::ValidateScene. Any problem -- a
// missing column, a non-numeric or non-finite cell, a score outside 1..5, a
// short row, rows of one Stamp with different features -- is an
// INVALID_ARGUMENT naming file, line and column, e.g.
//   "not_normallized.csv:17: column 'Carry drinks' (35): '7' is not a score in 1..5".
StatusOr<Dataset> ReadMannersDbCsv(const std::string& path);

// The same from an already parsed table (used by ReadDataset's auto-detect).
StatusOr<Dataset> MannersDbFromTable(const CsvTable& table);

// True when the header has `Stamp` and all 29 MANNERS-DB feature columns.
bool IsMannersDbHeader(const std::vector<std::string>& header);

// MANNERS-DB column holding score slot s (0..7); slot 7 is the shared
// "Cleaning (Picking up stuff) / Starting conversation" column.
std::string_view MannersDbScoreColumn(int slot);

}  // namespace grace::data
