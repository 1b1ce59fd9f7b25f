// The hallway model's named parameters (docs/hallway.md, "Parameters").
#include "worlds/hallway/parameters.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>

#include <fmt/format.h>

namespace marie::worlds::hallway {
namespace {

constexpr double kDegree = kPi / 180;

// The sonar's noise shares: setting one leaves the others and gives the rest
// to the true echo, so that they always sum to 1.
void setHitShare(HallwayParameters& p) {
  p.noise.hit = 1 - p.noise.shortReading - p.noise.maxReading - p.noise.random;
}

double number(std::string_view name, const std::string& text) {
  double value = 0;
  const char* end = text.data() + text.size();
  auto [stop, error] = std::from_chars(text.data(), end, value);
  if (error != std::errc() || stop != end || !std::isfinite(value))
    throw WorldError(
        fmt::format("hallway parameter `{}` expects a number, found `{}`", name, text));
  return value;
}

}  // namespace

const std::vector<NamedParameter>& namedParameters() {
  using P = HallwayParameters;
  static const std::vector<NamedParameter> list{
      {"look_ahead", "m", "the driver's pure-pursuit look-ahead", 0.1, 5, false,
       [](const P& p) { return p.lookAhead; }, [](P& p, double v) { p.lookAhead = v; }},
      {"obstacle_growth", "m", "how far the planner's map grows every occupied cell", 0, 2, false,
       [](const P& p) { return p.grid.inflation; }, [](P& p, double v) { p.grid.inflation = v; }},
      {"sonar_range_error", "share", "sigma of an echo's range, as a share of the range", 0, 0.5,
       false, [](const P& p) { return p.wideBeam.relativeError; },
       [](P& p, double v) { p.wideBeam.relativeError = p.narrowBeam.relativeError = v; }},
      {"sonar_short_share", "share", "readings cut short by something unmapped", 0, 1, false,
       [](const P& p) { return p.noise.shortReading; },
       [](P& p, double v) {
         p.noise.shortReading = v;
         setHitShare(p);
       }},
      {"sonar_max_share", "share", "readings lost (maximum range)", 0, 1, false,
       [](const P& p) { return p.noise.maxReading; },
       [](P& p, double v) {
         p.noise.maxReading = v;
         setHitShare(p);
       }},
      {"sonar_random_share", "share", "readings at a random range", 0, 1, false,
       [](const P& p) { return p.noise.random; },
       [](P& p, double v) {
         p.noise.random = v;
         setHitShare(p);
       }},
      {"wide_beam", "deg", "half the opening of a wide sonar beam", 1, 45, false,
       [](const P& p) { return p.wideBeam.halfBeam / kDegree; },
       [](P& p, double v) { p.wideBeam.halfBeam = v * kDegree; }},
      {"default_safety", "m", "safety distance ahead when no operation gives one", 0, 3, false,
       [](const P& p) { return p.defaultSafety; }, [](P& p, double v) { p.defaultSafety = v; }},
      {"safety_margin", "m", "how much wider than the chair the safety zone is, each side", 0, 1,
       false, [](const P& p) { return p.safetyMargin; },
       [](P& p, double v) { p.safetyMargin = v; }},
      {"obstacle_confirmations", "cycles", "cycles with an echo in the zone before obstacle_near",
       1, 50, true, [](const P& p) { return double(p.obstacleConfirmations); },
       [](P& p, double v) { p.obstacleConfirmations = static_cast<int>(v); }},
      {"goal_tolerance", "m",
       "how near a path's end counts as there, when drive_path gives no tolerance", 0.01, 2, false,
       [](const P& p) { return p.goalTolerance; }, [](P& p, double v) { p.goalTolerance = v; }},
      {"plan_time", "s", "the path planner's computation time", 0, 60, false,
       [](const P& p) { return p.planSeconds; }, [](P& p, double v) { p.planSeconds = v; }},
      {"turn_rate", "rad/s", "turning and scanning on the spot", 0.05, 3, false,
       [](const P& p) { return p.turnRate; }, [](P& p, double v) { p.turnRate = v; }},
      {"fresh_distance", "m", "distance after a scan before the map counts as stale", 0, 20, false,
       [](const P& p) { return p.freshDistance; }, [](P& p, double v) { p.freshDistance = v; }},
      {"map_range", "m", "how far sonar readings are trusted for the map", 0.2, 10.7, false,
       [](const P& p) { return p.grid.mapRange; }, [](P& p, double v) { p.grid.mapRange = v; }},
      {"start_position_sigma", "m", "spread of the start position between runs", 0, 1, false,
       [](const P& p) { return p.startPositionSigma; },
       [](P& p, double v) { p.startPositionSigma = v; }},
      {"start_heading_sigma", "deg", "spread of the start heading between runs", 0, 30, false,
       [](const P& p) { return p.startHeadingSigma / kDegree; },
       [](P& p, double v) { p.startHeadingSigma = v * kDegree; }},
      {"wheelbase_sigma", "share", "spread of the true wheelbase between runs", 0, 0.1, false,
       [](const P& p) { return p.wheelbaseRatioSigma; },
       [](P& p, double v) { p.wheelbaseRatioSigma = v; }},
  };
  return list;
}

void applyParameters(HallwayParameters& parameters,
                     const std::vector<std::pair<std::string, std::string>>& values) {
  const std::vector<NamedParameter>& list = namedParameters();
  for (const auto& [name, text] : values) {
    // Compared through a reference of its own: clang before 16 cannot
    // capture a structured binding, and the fuzz preset builds with clang.
    const std::string& wanted = name;
    auto found = std::find_if(list.begin(), list.end(),
                              [&](const NamedParameter& p) { return p.name == wanted; });
    if (found == list.end())
      throw WorldError(fmt::format(
          "the hallway has no parameter `{}` (`marie experiment --list-parameters --world "
          "hallway` lists them)",
          name));
    double value = number(name, text);
    if (value < found->low || value > found->high || (found->whole && value != std::floor(value)))
      throw WorldError(fmt::format("hallway parameter `{}` expects {} from {} to {} {}, found `{}`",
                                   name, found->whole ? "a whole number" : "a value", found->low,
                                   found->high, found->unit, text));
    found->set(parameters, value);
  }
  if (parameters.noise.hit < 0)
    throw WorldError(
        "the hallway's sonar shares (sonar_short_share, sonar_max_share, sonar_random_share) "
        "add up to more than 1");
}

}  // namespace marie::worlds::hallway
