// The writers of `grace reproduce`'s report (JSON, Markdown, HTML); apart
// from reproduce.cc, which runs the evaluations, because they only format.
#include <cmath>
#include <string>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "common/eval/reproduce.h"

namespace grace::eval {
namespace {

std::string Num(double v, int digits = 3) { return std::isnan(v) ? "-" : fmt::format("{:.{}f}", v, digits); }

// The paper's numbers are printed with the digits the paper gives (two;
// four for Zhang et al.'s anchor).
std::string PaperNum(double v) {
  if (std::isnan(v)) return "-";
  return std::abs(v * 100 - std::round(v * 100)) < 1e-9 ? fmt::format("{:.2f}", v) : fmt::format("{:.4f}", v);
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
  return {{"synthetic_twin", true}, {"rows", rows}, {"figures", r.figures}, {"conclusion", r.conclusion},
          {"settings", r.settings}, {"seconds", r.seconds}};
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
  std::string section;
  for (const auto& c : r.rows) {
    if (c.section != section) {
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
  std::string section;
  for (const auto& c : r.rows) {
    if (c.section != section) {
      if (!section.empty()) h += "</table>";
      section = c.section;
      h += "<h2>" + esc(section) + "</h2><table><tr><th>figure</th><th>paper</th><th>ours</th><th>ours - paper</th>"
           "<th>kind</th><th>note</th></tr>";
    }
    h += "<tr><td>" + esc(c.item) + "</td><td>" + PaperNum(c.paper) + "</td><td>" + Num(c.ours) + "</td><td>" +
         (std::isnan(c.paper) || std::isnan(c.ours) ? "-" : fmt::format("{:+.3f}", c.ours - c.paper)) + "</td><td>" +
         c.kind + "</td><td>" + esc(c.note) + "</td></tr>";
  }
  if (!section.empty()) h += "</table>";
  return h + "</body></html>\n";
}

}  // namespace grace::eval
