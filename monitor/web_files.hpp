// The monitor's page, built into the program from monitor/web/ (see
// docs/monitor.md, "The page"): a robot program that links the monitor
// serves it wherever it is installed, with no data files to find.
#pragma once

#include <string_view>
#include <vector>

namespace marie::monitor {

struct WebFile {
  std::string_view name;  // `index.html`, `monitor.js`
  std::string_view type;  // its content type
  std::string_view content;
};

// Generated at build time (cmake/embed_web.cmake).
const std::vector<WebFile>& webFiles();

}  // namespace marie::monitor
