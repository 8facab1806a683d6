// The writers of `grace reproduce`'s report (JSON, Markdown, HTML); apart
// from reproduce.cc, which runs the evaluations, because they only format.
#include <cmath>
#include <string>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "common/eval/reproduce.h"
#include "common/eval/reproduce_steps.h"

namespace grace::eval {
namespace {

std::string Num(double v, int digits = 3) { return std::isnan(v) ? "-" : fmt::format("{:.{}f}", v, digits); }

// The paper's numbers are printed with the digits the paper gives (two;
// four for Zhang et al.'s anchor).
std::string PaperNum(double v) {
  if (std::isnan(v)) return "-";
  return std::abs(v * 100 - std::round(v * 100)) < 1e-9 ? fmt::format("{:.2f}", v) : fmt::format("{:.4f}", v);
}

nlohmann::json Number(double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); }
double Number(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : TwinStatistics::kUnknown;
}

// The fields of TwinStatistics, by their JSON names.
constexpr std::pair<const char*, double TwinStatistics::*> kStatistics[] = {
    {"target_std_features", &TwinStatistics::target_std_features},
    {"target_std_correctors", &TwinStatistics::target_std_correctors},
    {"target_std_grace", &TwinStatistics::target_std_grace},
    {"target_std_within_action", &TwinStatistics::target_std_within_action},
    {"human_state_busy", &TwinStatistics::human_state_busy},
    {"human_state_available", &TwinStatistics::human_state_available},
    {"busy_one_on_sofa", &TwinStatistics::busy_one_on_sofa},
    {"reading_one_on_sofa_max", &TwinStatistics::reading_one_on_sofa_max},
    {"busy_best_case", &TwinStatistics::busy_best_case},
};

std::string DerivedMarkdown(const internal::DerivedSection& d) {
  std::string md = "\n### " + d.title + "\n\n";
  if (!d.header.empty()) {
    md += "| " + fmt::format("{}", fmt::join(d.header, " | ")) + " |\n|";
    for (size_t i = 0; i < d.header.size(); ++i) md += "---|";
    md += "\n";
    for (const auto& row : d.cells) md += "| " + fmt::format("{}", fmt::join(row, " | ")) + " |\n";
    md += "\n";
  }
  for (const auto& p : d.paragraphs) md += p + "\n\n";
  return md;
}

// The derived section that follows a section of rows, if any.
const internal::DerivedSection* DerivedAfter(const std::string& section, const internal::DerivedSection& spread,
                                             const internal::DerivedSection& fig3) {
  if (section.rfind("Table III, MANNERS-DB+", 0) == 0) return &spread;
  if (section.rfind("Fig. 3", 0) == 0) return &fig3;
  return nullptr;
}

}  // namespace

nlohmann::json ReportJson(const ReproduceResult& r) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& c : r.rows) {
    rows.push_back({{"section", c.section}, {"item", c.item},
                    {"paper", std::isnan(c.paper) ? nlohmann::json(nullptr) : nlohmann::json(c.paper)},
                    {"ours", std::isnan(c.ours) ? nlohmann::json(nullptr) : nlohmann::json(c.ours)},
                    {"kind", c.kind}, {"note", c.note}});
  }
  nlohmann::json stats = nlohmann::json::object();
  for (const auto& [key, field] : kStatistics) stats[key] = Number(r.twin_statistics.*field);
  return {{"synthetic_twin", true}, {"rows", rows}, {"figures", r.figures}, {"conclusion", r.conclusion},
          {"settings", r.settings}, {"seconds", r.seconds},
          {"twin", {{"seed", r.twin_seed}, {"scenes_per_robot", r.twin_scenes_per_robot}}},
          {"twin_statistics", stats}};
}

StatusOr<ReproduceResult> ReportFromJson(const nlohmann::json& j) {
  if (!j.is_object() || !j.contains("rows") || !j["rows"].is_array()) {
    return InvalidArgument("report.json: no 'rows' array (not written by grace reproduce?)");
  }
  ReproduceResult r;
  try {
    for (const auto& row : j["rows"]) {
      r.rows.push_back({row.at("section").get<std::string>(), row.at("item").get<std::string>(), Number(row, "paper"),
                        Number(row, "ours"), row.at("kind").get<std::string>(), row.value("note", std::string())});
    }
    r.figures = j.value("figures", nlohmann::json::object());
    r.conclusion = j.value("conclusion", std::string());
    r.settings = j.value("settings", std::string());
    r.seconds = j.value("seconds", 0.0);
    if (j.contains("twin")) {
      r.twin_seed = j["twin"].at("seed").get<uint64_t>();
      r.twin_scenes_per_robot = j["twin"].at("scenes_per_robot").get<int>();
    }
    if (j.contains("twin_statistics")) {
      for (const auto& [key, field] : kStatistics) r.twin_statistics.*field = Number(j["twin_statistics"], key);
    }
    // The sensitivity table is drawn from the figure data.
    if (r.figures.contains("sensitivity")) {
      const auto& s = r.figures["sensitivity"];
      for (const auto& p : s.at("points")) {
        r.sensitivity.push_back(
            {p.at("share").get<double>(), p.at("ae_rmse").get<double>(), p.at("grace_rmse").get<double>()});
      }
      r.default_explained_share = s.at("default_share").get<double>();
      r.share_for_paper_gain = s.at("share_for_paper_gain").get<double>();
    }
  } catch (const nlohmann::json::exception& e) {
    return InvalidArgument(std::string("report.json: ") + e.what());
  }
  return r;
}

std::string ReportMarkdown(const ReproduceResult& r) {
  std::string md = "# GRACE paper vs this project (`grace reproduce`)\n\n";
  md += "Every published figure the project can compute, beside the project's number. **kind**: `real` = computed "
        "on real MANNERS-DB; `fitted` = the SYNTHETIC MANNERS-DB+ twin was calibrated to this number; `prediction` "
        "= a twin number that was not fitted (GRACE's rows never are). Numbers on the twin are **SYNTHETIC**: the "
        "twin imitates MANNERS-DB+, it is not MANNERS-DB+.\n\n";
  md += "Settings: " + r.settings + fmt::format(". Wall time {:.0f} s.\n\n", r.seconds);
  md += "## Sensitivity of GRACE's gain to explanation informativeness\n\n" + r.conclusion + "\n\n";
  md += "| explained share | AE RMSE | GRACE RMSE | gain |\n|---|---|---|---|\n";
  for (const auto& p : r.sensitivity) {
    md += fmt::format("| {:.2f}{} | {} | {} | {} |\n", p.explained_share,
                      std::abs(p.explained_share - r.default_explained_share) < 1e-9 ? " (default)" : "",
                      Num(p.ae_rmse, 4), Num(p.grace_rmse, 4), Num(p.gain(), 4));
  }
  md += "\n![sensitivity](fig_sensitivity.png)\n\n";
  const internal::DerivedSection spread = internal::SpreadSection(r), fig3 = internal::FigureThreeNote(r);
  std::string section;
  for (const auto& c : r.rows) {
    if (c.section != section) {
      if (const auto* d = DerivedAfter(section, spread, fig3)) md += DerivedMarkdown(*d);
      section = c.section;
      md += "\n## " + section + "\n\n";
      if (section.rfind("Table I,", 0) == 0 && section.find("MANNERS-DB+") != std::string::npos) {
        md += "![Table I](fig_table1.png) ![reliability](fig_gate_reliability.png)\n\n";
      } else if (section.rfind("Table II, MANNERS-DB+", 0) == 0) {
        md += "![Table II](fig_table2.png)\n\n";
      } else if (section.rfind("Table III, MANNERS-DB+", 0) == 0) {
        md += "![Table III](fig_table3.png)\n\n";
      }
      md += "| figure | paper | ours | ours - paper | kind | note |\n|---|---|---|---|---|---|\n";
    }
    md += fmt::format("| {} | {} | {} | {} | {} | {} |\n", c.item, PaperNum(c.paper), Num(c.ours),
                      std::isnan(c.paper) || std::isnan(c.ours) ? "-" : fmt::format("{:+.3f}", c.ours - c.paper),
                      c.kind, c.note);
  }
  if (const auto* d = DerivedAfter(section, spread, fig3)) md += DerivedMarkdown(*d);
  return md;
}

std::string ReportHtml(const ReproduceResult& r) {
  auto esc = [](const std::string& s) {
    std::string o;
    for (char ch : s) {
      if (ch == '<') o += "&lt;";
      else if (ch == '>') o += "&gt;";
      else if (ch == '&') o += "&amp;";
      else o += ch;
    }
    return o;
  };
  std::string h = "<!doctype html><html><head><meta charset=\"utf-8\"><title>GRACE reproduce</title><style>"
                  "body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse}"
                  "td,th{border:1px solid #ccc;padding:2px 6px}img{max-width:520px}</style></head><body>";
  h += "<h1>GRACE paper vs this project</h1><p>Twin numbers are <b>SYNTHETIC</b>. kind: real / fitted / "
       "prediction.</p><p>" + esc(r.settings) + fmt::format(". Wall time {:.0f} s.</p>", r.seconds);
  h += "<h2>Sensitivity</h2><p>" + esc(r.conclusion) + "</p><img src=\"fig_sensitivity.png\">";
  h += "<p><img src=\"fig_table1.png\"><img src=\"fig_gate_reliability.png\"><img src=\"fig_table2.png\">"
       "<img src=\"fig_table3.png\"></p>";
  const internal::DerivedSection spread = internal::SpreadSection(r), fig3 = internal::FigureThreeNote(r);
  auto derived = [&](const std::string& after) {
    const auto* d = DerivedAfter(after, spread, fig3);
    if (d == nullptr) return;
    h += "<h3>" + esc(d->title) + "</h3>";
    if (!d->header.empty()) {
      h += "<table><tr>";
      for (const auto& x : d->header) h += "<th>" + esc(x) + "</th>";
      h += "</tr>";
      for (const auto& row : d->cells) {
        h += "<tr>";
        for (const auto& x : row) h += "<td>" + esc(x) + "</td>";
        h += "</tr>";
      }
      h += "</table>";
    }
    for (const auto& p : d->paragraphs) h += "<p>" + esc(p) + "</p>";
  };
  std::string section;
  for (const auto& c : r.rows) {
    if (c.section != section) {
      if (!section.empty()) h += "</table>";
      derived(section);
      section = c.section;
      h += "<h2>" + esc(section) + "</h2><table><tr><th>figure</th><th>paper</th><th>ours</th><th>ours - paper</th>"
           "<th>kind</th><th>note</th></tr>";
    }
    h += "<tr><td>" + esc(c.item) + "</td><td>" + PaperNum(c.paper) + "</td><td>" + Num(c.ours) + "</td><td>" +
         (std::isnan(c.paper) || std::isnan(c.ours) ? "-" : fmt::format("{:+.3f}", c.ours - c.paper)) + "</td><td>" +
         c.kind + "</td><td>" + esc(c.note) + "</td></tr>";
  }
  if (!section.empty()) h += "</table>";
  derived(section);
  return h + "</body></html>\n";
}

}  // namespace grace::eval
