#include "common/data/llm_results/llm_results.h"

#include "common/data/csv/csv.h"

namespace grace::data {

StatusOr<std::vector<LlmResultRow>> ReadLlmResultsCsv(const std::string& path) {
  GRACE_ASSIGN_OR_RETURN(const CsvTable t, ReadCsvFile(path));
  auto id_col = t.RequireColumn("stamp_id");
  auto prompt_col = t.RequireColumn("prompt");
  auto action_col = t.RequireColumn("action");
  auto sum_col = t.RequireColumn("sum of prob");
  for (const Status& st : {id_col.status(), prompt_col.status(), action_col.status(), sum_col.status()}) {
    GRACE_RETURN_IF_ERROR(st);
  }
  std::array<int, 5> prob_cols{};
  for (int j = 0; j < 5; ++j) {
    GRACE_ASSIGN_OR_RETURN(auto c, t.RequireColumn(std::string(1, static_cast<char>('A' + j))));
    prob_cols[j] = c;
  }
  const std::string shared_column(core::ActionColumn(core::Action::kCleaning));

  std::vector<LlmResultRow> out;
  out.reserve(t.rows.size());
  for (const CsvRecord& row : t.rows) {
    LlmResultRow r;
    r.line = row.line;
    r.scene_id = row.fields[*id_col];
    if (r.scene_id.empty()) return t.CellError(row, *id_col, "is empty, expected a scene id");
    r.prompt = row.fields[*prompt_col];
    if (r.prompt.empty()) return t.CellError(row, *prompt_col, "is empty, expected the prompt");
    const std::string& action_text = row.fields[*action_col];
    if (action_text == shared_column) {
      const bool clean = r.prompt.find("to clean (pick up stuff)") != std::string::npos;
      const bool talk = r.prompt.find("to start conversation") != std::string::npos;
      if (clean == talk) {
        return t.CellError(row, *prompt_col,
                           "names neither or both of 'to clean (pick up stuff)' and 'to start conversation'; "
                           "cannot resolve the 8th action");
      }
      r.action = clean ? core::Action::kCleaning : core::Action::kStartingConversation;
    } else {
      auto a = core::ParseAction(action_text);
      if (!a.ok()) return t.CellError(row, *action_col, "is not a MANNERS-DB action");
      r.action = *a;
    }
    for (int j = 0; j < 5; ++j) {
      GRACE_ASSIGN_OR_RETURN(auto v, t.Number(row, prob_cols[j]));
      if (v < 0.0 || v > 1.0) return t.CellError(row, prob_cols[j], "is not a probability in [0, 1]");
      r.probs[j] = v;
    }
    GRACE_ASSIGN_OR_RETURN(auto s, t.Number(row, *sum_col));
    r.sum_of_prob = s;
    out.push_back(std::move(r));
  }
  return out;
}

double ExpectedScore(const std::array<double, 5>& probs) {
  double total = 0, weighted = 0;
  for (int j = 0; j < 5; ++j) {
    total += probs[j];
    weighted += (j + 1) * probs[j];
  }
  return total > 0 ? weighted / total : 3.0;
}

}  // namespace grace::data
