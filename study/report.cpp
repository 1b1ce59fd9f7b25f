// The experiment's HTML report and the single-run SVG: plain string building,
// the map drawn in pixels from the map's metres (y up in the world, down on
// the page).
#include "study/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iterator>
#include <optional>
#include <stdexcept>

#include <fmt/format.h>

#include "diagnostics/output_file.hpp"

namespace marie::study::report {
namespace {

using experiment::StrategySummary;
using experiment::TrialRecord;
using runtime::MapDrawing;

std::string escape(std::string_view text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// The colour of a line or block; a style the map does not list draws black.
std::string_view colour(const MapDrawing& map, std::size_t style) {
  return style < map.styles.size() ? std::string_view(map.styles[style].colour) : "#000";
}

// Metres to pixels, with a margin around the map's bounds.
struct Frame {
  double scale = 40;
  double margin = 20;
  double minX = 0, maxY = 0;
  double width = 0, height = 0;
  explicit Frame(const MapDrawing& map, double pixelsPerMetre = 40) : scale(pixelsPerMetre) {
    minX = map.bounds.min.x;
    maxY = map.bounds.max.y;
    width = (map.bounds.max.x - minX) * scale + 2 * margin;
    height = (maxY - map.bounds.min.y) * scale + 2 * margin;
  }
  double x(double mx) const { return margin + (mx - minX) * scale; }
  double y(double my) const { return margin + (maxY - my) * scale; }
};

void appendPoint(std::string& out, const Frame& f, double x, double y) {
  out += fmt::format("{:.1f},{:.1f} ", f.x(x), f.y(y));
}

constexpr double kLegendEntry = 95;  // pixels from one legend entry to the next

constexpr std::string_view kMapStyle =
    "<style>"
    ".wall{stroke-width:3;stroke-linecap:round}"
    ".region{fill:none;stroke:#999;stroke-dasharray:6 4;stroke-width:1}"
    ".rlabel{font:13px sans-serif;fill:#666}"
    ".plabel{font:bold 12px sans-serif;fill:#222}"
    ".ok{fill:none;stroke:#2a9d55;stroke-opacity:.25;stroke-width:1.2}"
    ".fail{fill:none;stroke:#d62828;stroke-opacity:.35;stroke-width:1.2}"
    ".cut{fill:none;stroke:#8e44ad;stroke-opacity:.35;stroke-width:1.2}"
    ".end{stroke:none}"
    "</style>";

// Areas, blocks and lines.
void drawMap(std::string& out, const MapDrawing& map, const Frame& f) {
  for (const MapDrawing::Area& a : map.areas) {
    out += fmt::format(
        "<rect class=\"region\" x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\"/>",
        f.x(a.rect.min.x), f.y(a.rect.max.y), (a.rect.max.x - a.rect.min.x) * f.scale,
        (a.rect.max.y - a.rect.min.y) * f.scale);
    out += fmt::format("<text class=\"rlabel\" x=\"{:.1f}\" y=\"{:.1f}\">{}</text>",
                       f.x(a.rect.min.x) + 4, f.y(a.rect.max.y) + 15, escape(a.name));
  }
  for (const MapDrawing::Block& b : map.blocks) {
    out += fmt::format(
        "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" "
        "fill=\"{}\"><title>{}</title></rect>",
        f.x(b.rect.min.x), f.y(b.rect.max.y), (b.rect.max.x - b.rect.min.x) * f.scale,
        (b.rect.max.y - b.rect.min.y) * f.scale, colour(map, b.style), escape(b.label));
  }
  for (const MapDrawing::Line& l : map.lines) {
    out += fmt::format(
        "<line class=\"wall\" x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" "
        "stroke=\"{}\"/>",
        f.x(l.a.x), f.y(l.a.y), f.x(l.b.x), f.y(l.b.y), colour(map, l.style));
  }
}

void drawPlaces(std::string& out, const MapDrawing& map, const Frame& f) {
  for (const MapDrawing::Place& p : map.places) {
    out += fmt::format(
        "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"6\" fill=\"{}\" stroke=\"#fff\" "
        "stroke-width=\"1.5\"/>",
        f.x(p.at.x), f.y(p.at.y), p.start ? "#2a9d55" : "#222");
    out += fmt::format("<text class=\"plabel\" x=\"{:.1f}\" y=\"{:.1f}\">{}</text>",
                       f.x(p.at.x) + 8, f.y(p.at.y) - 8, escape(p.name));
  }
}

// One entry per style, kLegendEntry apart; the caller places what follows.
void drawStyleLegend(std::string& out, const MapDrawing& map, double x, double y) {
  for (const MapDrawing::Style& style : map.styles) {
    out += fmt::format(
        "<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{2:.1f}\" y2=\"{1:.1f}\" stroke=\"{3}\" "
        "stroke-width=\"4\"/>"
        "<text class=\"rlabel\" x=\"{4:.1f}\" y=\"{5:.1f}\">{6}</text>",
        x, y, x + 20, style.colour, x + 25, y + 4, escape(style.name));
    x += kLegendEntry;
  }
}

std::string openSvg(double width, double height) {
  return fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0:.0f}\" height=\"{1:.0f}\" "
      "viewBox=\"0 0 {0:.0f} {1:.0f}\">",
      width, height);
}

// The map with every trial of one strategy drawn on it.
std::string trialsSvg(const MapDrawing& map, const std::string& strategy,
                      const std::vector<TrialRecord>& records) {
  Frame f(map);
  constexpr double kLegend = 30;
  std::string out = openSvg(f.width, f.height + kLegend);
  out += kMapStyle;
  out += "<rect width=\"100%\" height=\"100%\" fill=\"#fff\"/>";
  drawMap(out, map, f);
  // Failures last, so that they are not hidden under the successes.
  for (int pass = 0; pass < 2; ++pass) {
    for (const TrialRecord& r : records) {
      if (r.strategy != strategy || r.trajectory.size() < 2 || r.success != (pass == 0)) continue;
      out += fmt::format("<polyline class=\"{}\" points=\"", r.success       ? "ok"
                                                             : r.cut.empty() ? "fail"
                                                                             : "cut");
      for (const experiment::Point& p : r.trajectory) appendPoint(out, f, p.x, p.y);
      out.back() = '"';
      out += "/>";
    }
  }
  // End points of failed trials: where they stopped.
  for (const TrialRecord& r : records) {
    if (r.strategy != strategy || r.success || r.trajectory.empty()) continue;
    const experiment::Point& p = r.trajectory.back();
    out += fmt::format("<circle class=\"end\" cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"2.5\" fill=\"{}\"/>",
                       f.x(p.x), f.y(p.y), r.cut.empty() ? "#d62828" : "#8e44ad");
  }
  drawPlaces(out, map, f);
  drawStyleLegend(out, map, f.margin, f.height + 12);
  double x = f.margin + kLegendEntry * static_cast<double>(map.styles.size());
  for (auto [label, colour] :
       {std::pair{"success", "#2a9d55"}, {"failure", "#d62828"}, {"max time", "#8e44ad"}}) {
    out += fmt::format(
        "<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{2:.1f}\" y2=\"{1:.1f}\" stroke=\"{3}\" "
        "stroke-width=\"3\"/>"
        "<text class=\"rlabel\" x=\"{4:.1f}\" y=\"{5:.1f}\">{6}</text>",
        x, f.height + 12, x + 20, colour, x + 25, f.height + 16, label);
    x += kLegendEntry;
  }
  out += "</svg>";
  return out;
}

// Success rate with its 95 % interval and useless-pick share, per strategy.
std::string comparisonSvg(const std::vector<StrategySummary>& summaries) {
  constexpr double kLeft = 50, kTop = 20, kPlotHeight = 220, kGroup = 150, kBar = 45;
  double width = kLeft + kGroup * static_cast<double>(summaries.size()) + 20;
  double height = kTop + kPlotHeight + 70;
  std::string out = openSvg(width, height);
  out += "<style>text{font:12px sans-serif;fill:#333}.grid{stroke:#ddd}</style>";
  out += "<rect width=\"100%\" height=\"100%\" fill=\"#fff\"/>";
  auto y = [&](double share) { return kTop + (1 - share) * kPlotHeight; };
  for (int tick = 0; tick <= 10; tick += 2) {
    double v = tick / 10.0;
    out += fmt::format("<line class=\"grid\" x1=\"{}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\"/>",
                       kLeft, y(v), width - 10, y(v));
    out += fmt::format("<text x=\"{}\" y=\"{:.1f}\" text-anchor=\"end\">{}%</text>", kLeft - 6,
                       y(v) + 4, tick * 10);
  }
  for (std::size_t i = 0; i < summaries.size(); ++i) {
    const StrategySummary& s = summaries[i];
    double x0 = kLeft + kGroup * static_cast<double>(i) + 20;
    out += fmt::format(
        "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{}\" height=\"{:.1f}\" "
        "fill=\"#3d7ebf\"><title>success {:.1f}%</title></rect>",
        x0, y(s.successRate), kBar, kPlotHeight * s.successRate, 100 * s.successRate);
    double cx = x0 + kBar / 2;
    out += fmt::format(
        "<path d=\"M{0:.1f} {1:.1f}V{2:.1f}M{3:.1f} {1:.1f}H{4:.1f}M{3:.1f} {2:.1f}H{4:.1f}\" "
        "stroke=\"#111\" stroke-width=\"1.5\"/>",
        cx, y(s.successCi95.high), y(s.successCi95.low), cx - 8, cx + 8);
    out += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{:.1f}%</text>", cx,
                       y(s.successCi95.high) - 5, 100 * s.successRate);
    double x1 = x0 + kBar + 10;
    out += fmt::format(
        "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{}\" height=\"{:.1f}\" "
        "fill=\"#e08a2c\"><title>useless picks {:.1f}%</title></rect>",
        x1, y(s.uselessPickShare), kBar, kPlotHeight * s.uselessPickShare,
        100 * s.uselessPickShare);
    out += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{:.1f}%</text>",
                       x1 + kBar / 2, y(s.uselessPickShare) - 5, 100 * s.uselessPickShare);
    out += fmt::format(
        "<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\" "
        "style=\"font-weight:bold\">{}</text>",
        x0 + kBar + 5, kTop + kPlotHeight + 18, escape(s.name));
  }
  double ly = kTop + kPlotHeight + 45;
  out += fmt::format(
      "<rect x=\"{}\" y=\"{:.1f}\" width=\"14\" height=\"10\" fill=\"#3d7ebf\"/>"
      "<text x=\"{}\" y=\"{:.1f}\">success rate (bar: 95% Wilson interval)</text>",
      kLeft, ly, kLeft + 20, ly + 9);
  out += fmt::format(
      "<rect x=\"{}\" y=\"{:.1f}\" width=\"14\" height=\"10\" fill=\"#e08a2c\"/>"
      "<text x=\"{}\" y=\"{:.1f}\">useless-pick share</text>",
      kLeft, ly + 16, kLeft + 20, ly + 25);
  out += "</svg>";
  return out;
}

std::string summaryTable(const std::vector<StrategySummary>& summaries) {
  std::string out = "<table><tr><th></th>";
  for (const StrategySummary& s : summaries) out += "<th>" + escape(s.name) + "</th>";
  out += "</tr>";
  for (const experiment::SummaryRow& row : experiment::summaryRows(summaries)) {
    out += "<tr><td>" + escape(row.label) + "</td>";
    for (const std::string& cell : row.cells) out += "<td class=\"n\">" + escape(cell) + "</td>";
    out += "</tr>";
  }
  out += "</table>";
  return out;
}

std::string failureTables(const StrategySummary& s) {
  if (s.successes == s.trials) return {};
  std::string out =
      fmt::format("<h3>Where <code>{}</code> failed</h3><div class=\"pair\">", escape(s.name));
  if (s.observed) {
    std::vector<std::pair<std::uint64_t, std::string>> rows;
    for (const auto& [key, n] : s.failuresByRegion) rows.emplace_back(n, key);
    std::sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : a.second < b.second;
    });
    out += "<table><tr><th>region</th><th>failures</th></tr>";
    for (const auto& [n, key] : rows)
      out +=
          fmt::format("<tr><td><code>{}</code></td><td class=\"n\">{}</td></tr>", escape(key), n);
    out += "</table>";
  }
  out += "<table><tr><th>node</th><th>reason</th><th>failures</th></tr>";
  for (const auto& [node, reasons] : s.failuresByNode) {
    for (const auto& [reason, n] : reasons)
      out += fmt::format(
          "<tr><td><code>{}</code></td><td><code>{}</code></td><td class=\"n\">{}</td></tr>",
          escape(node), escape(reason), n);
  }
  out += "</table></div>";
  return out;
}

std::string macroTable(const StrategySummary& s) {
  if (s.macros.empty()) return {};
  std::string out = fmt::format(
      "<h3>Macros of <code>{}</code></h3><table><tr><th>macro</th><th>inserted</th>"
      "<th>useless</th><th>successful missions it took part in</th></tr>",
      escape(s.name));
  for (const auto& [name, m] : s.macros)
    out += fmt::format(
        "<tr><td><code>{}</code></td><td class=\"n\">{}</td><td class=\"n\">{}</td>"
        "<td class=\"n\">{}</td></tr>",
        escape(name), m.inserted, m.useless, m.inSuccesses);
  out += "</table>";
  return out;
}

// What only a world that shows its runs gives (the hallway).
std::string worldTable(const std::vector<StrategySummary>& summaries) {
  if (std::none_of(summaries.begin(), summaries.end(),
                   [](const StrategySummary& s) { return s.observed; }))
    return {};
  std::string out = "<h2>The world's figures</h2><table><tr><th></th>";
  for (const StrategySummary& s : summaries) out += "<th>" + escape(s.name) + "</th>";
  out += "</tr><tr><td>collisions</td>";
  for (const StrategySummary& s : summaries)
    out += fmt::format("<td class=\"n\">{}</td>", s.collisions);
  out += "</tr></table>";
  return out;
}

constexpr std::string_view kSeriesColours[] = {"#3d7ebf", "#d62828", "#2a9d55", "#e08a2c",
                                               "#8e44ad", "#17becf", "#7f7f7f", "#bcbd22"};

// One figure of a sweep against its parameter `k`: success with its interval
// (`time` false) or the median mission time of the successes (`time` true),
// a line per strategy and per value of the other parameters.
std::string sweepSvg(const std::vector<experiment::PointSummary>& points, std::size_t k,
                     bool time) {
  // The parameter's values in sweep order; at numeric positions when all are numbers.
  std::vector<std::string> values;
  for (const auto& point : points) {
    if (std::find(values.begin(), values.end(), point.parameters[k].second) == values.end())
      values.push_back(point.parameters[k].second);
  }
  std::vector<double> numeric;
  for (const std::string& v : values) {
    char* end = nullptr;
    double x = std::strtod(v.c_str(), &end);
    if (end == v.c_str() || *end != '\0' || !std::isfinite(x)) {
      numeric.clear();
      break;
    }
    numeric.push_back(x);
  }
  bool useNumbers = numeric.size() == values.size() && values.size() > 1 &&
                    *std::max_element(numeric.begin(), numeric.end()) >
                        *std::min_element(numeric.begin(), numeric.end());
  double lowX = useNumbers ? *std::min_element(numeric.begin(), numeric.end()) : 0;
  double highX = useNumbers ? *std::max_element(numeric.begin(), numeric.end())
                            : std::max<double>(1, static_cast<double>(values.size()) - 1);
  struct Series {
    std::string label;
    std::vector<std::pair<double, const StrategySummary*>> at;  // x, summary
  };
  std::vector<Series> series;
  double highY = 1;
  for (const auto& point : points) {
    std::string others;
    for (std::size_t i = 0; i < point.parameters.size(); ++i) {
      if (i != k)
        others += fmt::format(" {}={}", point.parameters[i].first, point.parameters[i].second);
    }
    auto v = static_cast<std::size_t>(
        std::find(values.begin(), values.end(), point.parameters[k].second) - values.begin());
    double x = useNumbers ? numeric[v] : static_cast<double>(v);
    for (const StrategySummary& s : point.strategies) {
      std::string label = s.name + others;
      auto found = std::find_if(series.begin(), series.end(),
                                [&](const Series& e) { return e.label == label; });
      if (found == series.end()) found = series.insert(series.end(), Series{label, {}});
      found->at.emplace_back(x, &s);
      if (time && s.medianMissionTimeS) highY = std::max(highY, *s.medianMissionTimeS * 1.1);
    }
  }
  constexpr double kLeft = 60, kTop = 20, kWidth = 420, kHeight = 220;
  double legendHeight = 16.0 * static_cast<double>(series.size()) + 10;
  double width = kLeft + kWidth + 30, height = kTop + kHeight + 45 + legendHeight;
  std::string out = openSvg(width, height);
  out += "<style>text{font:12px sans-serif;fill:#333}.grid{stroke:#ddd}</style>";
  out += "<rect width=\"100%\" height=\"100%\" fill=\"#fff\"/>";
  auto px = [&](double x) {
    return kLeft + 15 + (highX > lowX ? (x - lowX) / (highX - lowX) : 0.5) * (kWidth - 30);
  };
  auto py = [&](double y) { return kTop + (1 - y / (time ? highY : 1)) * kHeight; };
  for (int tick = 0; tick <= 5; ++tick) {
    double y = (time ? highY : 1) * tick / 5;
    out += fmt::format("<line class=\"grid\" x1=\"{}\" y1=\"{:.1f}\" x2=\"{}\" y2=\"{:.1f}\"/>",
                       kLeft, py(y), kLeft + kWidth, py(y));
    out +=
        fmt::format("<text x=\"{}\" y=\"{:.1f}\" text-anchor=\"end\">{}</text>", kLeft - 6,
                    py(y) + 4, time ? fmt::format("{:.0f} s", y) : fmt::format("{:.0f}%", 100 * y));
  }
  for (std::size_t v = 0; v < values.size(); ++v) {
    double x = px(useNumbers ? numeric[v] : static_cast<double>(v));
    out += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{}</text>", x,
                       kTop + kHeight + 16, escape(values[v]));
  }
  out += fmt::format(
      "<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\" "
      "style=\"font-weight:bold\">{}</text>",
      kLeft + kWidth / 2, kTop + kHeight + 34, escape(points.front().parameters[k].first));
  for (std::size_t i = 0; i < series.size(); ++i) {
    std::string_view c = kSeriesColours[i % std::size(kSeriesColours)];
    std::string line;
    for (const auto& [x, s] : series[i].at) {
      double y = time ? (s->medianMissionTimeS ? *s->medianMissionTimeS : -1) : s->successRate;
      if (y < 0) continue;  // no success: no median time
      line += fmt::format("{:.1f},{:.1f} ", px(x), py(y));
      if (!time)
        out += fmt::format(
            "<path d=\"M{0:.1f} {1:.1f}V{2:.1f}M{3:.1f} {1:.1f}H{4:.1f}M{3:.1f} {2:.1f}H{4:.1f}\" "
            "stroke=\"{5}\" stroke-width=\"1.2\"><title>{6:.1f}% [{7:.1f}, {8:.1f}]</title></path>",
            px(x), py(s->successCi95.high), py(s->successCi95.low), px(x) - 5, px(x) + 5, c,
            100 * s->successRate, 100 * s->successCi95.low, 100 * s->successCi95.high);
      out +=
          fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3\" fill=\"{}\"/>", px(x), py(y), c);
    }
    if (!line.empty()) {
      line.pop_back();
      out += fmt::format(
          "<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\" points=\"{}\"/>", c, line);
    }
    double ly = kTop + kHeight + 50 + 16.0 * static_cast<double>(i);
    out += fmt::format(
        "<line x1=\"{0}\" y1=\"{1:.1f}\" x2=\"{2}\" y2=\"{1:.1f}\" stroke=\"{3}\" "
        "stroke-width=\"3\"/>"
        "<text x=\"{4}\" y=\"{5:.1f}\">{6}</text>",
        kLeft, ly, kLeft + 20, c, kLeft + 26, ly + 4, escape(series[i].label));
  }
  out += "</svg>";
  return out;
}

std::string sweepSection(const std::vector<experiment::PointSummary>& points) {
  std::string out = "<h2>The sweep</h2>";
  for (std::size_t k = 0; k < points.front().parameters.size(); ++k) {
    out += fmt::format("<h3>Against <code>{}</code></h3><div class=\"pair\">",
                       escape(points.front().parameters[k].first));
    out += "<figure>" + sweepSvg(points, k, false) +
           "<figcaption>success rate (bars: 95% Wilson interval)</figcaption></figure>";
    out += "<figure>" + sweepSvg(points, k, true) +
           "<figcaption>median mission time of the successes</figcaption></figure></div>";
  }
  for (std::size_t p = 0; p < points.size(); ++p) {
    out += fmt::format("<h3>Point {}: <code>{}</code></h3>", p + 1,
                       escape(experiment::pointLabel(points[p].parameters)));
    out += summaryTable(points[p].strategies);
  }
  return out;
}

}  // namespace

std::string experimentHtml(const ExperimentReport& report) {
  std::string out =
      "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>marie "
      "experiment</title>"
      "<style>body{font:14px sans-serif;margin:24px;color:#222}"
      "table{border-collapse:collapse;margin:8px 16px 16px 0}"
      "td,th{border:1px solid #ccc;padding:3px 8px}th{background:#f2f2f2}"
      "td.n{text-align:right}.pair{display:flex;flex-wrap:wrap;align-items:flex-start}"
      "code{font-size:12px}</style></head><body>";
  out += "<h1>marie experiment</h1>";
  out += "<p><code>" + escape(report.command) + "</code></p>";
  out += fmt::format("<h2>Summary{}</h2>", report.points.empty() ? "" : " (all points together)") +
         summaryTable(report.summaries);
  out += worldTable(report.summaries);
  if (!report.points.empty()) out += sweepSection(report.points);
  if (report.summaries.size() > 1)
    out += "<h2>Strategies compared</h2>" + comparisonSvg(report.summaries);
  if (report.map != nullptr && report.records != nullptr) {
    for (const StrategySummary& s : report.summaries) {
      out +=
          fmt::format("<h2>True paths: <code>{}</code> ({} trials)</h2>", escape(s.name), s.trials);
      out += trialsSvg(*report.map, s.name, *report.records);
    }
  }
  for (const StrategySummary& s : report.summaries) out += failureTables(s) + macroTable(s);
  out += "</body></html>\n";
  return out;
}

void writeExperimentReport(const std::string& dir, const ExperimentReport& report) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) throw std::runtime_error("cannot create the folder `" + dir + "`: " + error.message());
  std::string path = (std::filesystem::path(dir) / "index.html").string();
  std::string why;
  if (!writeWholeFile(path, experimentHtml(report), why))
    throw std::runtime_error("cannot write `" + path + "`: " + why);
}

std::string runSvg(const runtime::Observable& world, const std::vector<ReplanRecorder::Mark>& marks,
                   const std::string& title) {
  const MapDrawing& map = world.map();
  Frame f(map);
  const std::vector<runtime::PathSample> samples = world.trajectory();
  constexpr double kHeader = 30, kLine = 16;
  double listHeight = 40 + kLine * static_cast<double>(marks.size());
  std::string out = openSvg(f.width, kHeader + f.height + listHeight);
  out += kMapStyle;
  out +=
      "<style>.truth{fill:none;stroke:#111;stroke-width:2}"
      ".belief{fill:none;stroke:#3d7ebf;stroke-width:1.5;stroke-dasharray:5 3}"
      ".mark{font:bold 11px sans-serif;fill:#fff}.list{font:12px sans-serif;fill:#222}</style>";
  out += "<rect width=\"100%\" height=\"100%\" fill=\"#fff\"/>";
  out += fmt::format("<text class=\"plabel\" x=\"{}\" y=\"20\">{}</text>", f.margin, escape(title));
  out += fmt::format("<g transform=\"translate(0,{})\">", kHeader);
  drawMap(out, map, f);
  // Echoes as dots where each reading ended (max-range readings have none);
  // every third sensor cycle keeps the file small on long runs.
  for (const runtime::RangeEcho& e : world.echoes()) {
    if (e.maxRange || (e.t / 100) % 3 != 0) continue;
    out += fmt::format(
        "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"1.3\" fill=\"{}\" fill-opacity=\".45\"/>",
        f.x(e.to.x), f.y(e.to.y), e.wide ? "#e08a2c" : "#8e44ad");
  }
  if (samples.size() >= 2) {
    std::vector<experiment::Point> truth, belief;
    for (const runtime::PathSample& s : samples) {
      truth.push_back({float(s.truth.x), float(s.truth.y)});
      belief.push_back({float(s.estimate.x), float(s.estimate.y)});
    }
    for (auto [cls, points] : {std::pair{"truth", &truth}, {"belief", &belief}}) {
      out += fmt::format("<polyline class=\"{}\" points=\"", cls);
      for (const experiment::Point& p : experiment::simplify(*points, 0.01))
        appendPoint(out, f, p.x, p.y);
      out.back() = '"';
      out += "/>";
    }
  }
  if (std::optional<runtime::MapPoint> c = world.collision()) {
    out += fmt::format(
        "<path d=\"M{0:.1f} {1:.1f}l10 10m0 -10l-10 10\" transform=\"translate(-5,-5)\" "
        "stroke=\"#d62828\" stroke-width=\"3\"/>",
        f.x(c->x), f.y(c->y));
  }
  // Replan marks at the robot's true position at that time.
  for (std::size_t i = 0; i < marks.size(); ++i) {
    auto at = std::lower_bound(samples.begin(), samples.end(), marks[i].t,
                               [](const runtime::PathSample& s, Millis t) { return s.t < t; });
    if (at == samples.end()) {
      if (samples.empty()) continue;
      at = samples.end() - 1;
    }
    double x = f.x(at->truth.x), y = f.y(at->truth.y);
    out += fmt::format(
        "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"8\" fill=\"#c0392b\" fill-opacity=\".85\"/>"
        "<text class=\"mark\" x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{}</text>",
        x, y, x, y + 4, i + 1);
  }
  drawPlaces(out, map, f);
  drawStyleLegend(out, map, f.margin, f.height + 8);
  double y = f.height + 30;
  out += fmt::format(
      "<text class=\"list\" x=\"{}\" y=\"{:.1f}\">black: true path; dashed blue: dead-reckoned "
      "estimate; dots: sonar echoes (orange wide, violet narrow); red: planner stepped in</text>",
      f.margin, y);
  for (std::size_t i = 0; i < marks.size(); ++i) {
    y += kLine;
    out += fmt::format(
        "<text class=\"list\" x=\"{}\" y=\"{:.1f}\">{}. t = {:.1f} s: {} under {}</text>", f.margin,
        y, i + 1, double(marks[i].t) / 1000, escape(marks[i].macro), escape(marks[i].node));
  }
  out += "</g></svg>\n";
  return out;
}

bool RunDrawing::attach(runtime::World& world, std::string& error) {
  runtime::Observable* observable = world.observable();
  if (observable == nullptr) {
    error = "--svg draws runs of the hallway world only (use --world hallway or hallway:MAP)";
    return false;
  }
  observable->recordEchoes(true);
  world_ = observable;
  return true;
}

bool RunDrawing::write(const std::string& path, const std::string& title,
                       std::string& error) const {
  if (world_ == nullptr) {
    error = "no run to draw: attach() found no observable world";
    return false;
  }
  std::string why;
  if (!writeWholeFile(path, runSvg(*world_, recorder_.marks, title), why)) {
    error = "cannot write `" + path + "`: " + why;
    return false;
  }
  return true;
}

}  // namespace marie::study::report
