#pragma once
// Test helpers: render a page in headless Chromium (--dump-dom) and read
// back the SVG elements qcar::report wrote (their ids and data attributes).
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace qcar::report::test {

inline std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

/// The DOM Chromium serialises after loading `html_file` (scripts run);
/// throws std::runtime_error with the command when it fails.
inline std::string chromium_dom(const std::string& html_file, const std::string& screenshot = {}) {
  namespace fs = std::filesystem;
  const fs::path profile = fs::temp_directory_path() / ("qcar-chromium-" + std::to_string(getpid()) + "-" +
                                                        std::to_string(std::hash<std::string>{}(html_file)));
  fs::remove_all(profile);
  fs::create_directories(profile);
  const std::string flags =
      "--headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking "
      "--disable-component-update --disable-sync --virtual-time-budget=10000 --user-data-dir='" +
      profile.string() + "'";
  const std::string out = profile.string() + ".dom.html";
  std::string cmd = "chromium " + flags + " --dump-dom 'file://" + fs::absolute(html_file).string() + "' > '" + out +
                    "' 2>'" + profile.string() + ".log'";
  const int rc = std::system(cmd.c_str());
  std::string dom = slurp(out);
  const std::string log = slurp(profile.string() + ".log");
  if (!screenshot.empty()) {
    const std::string s = "chromium " + flags + " --window-size=1100,3000 --screenshot='" + screenshot + "' 'file://" +
                          fs::absolute(html_file).string() + "' >/dev/null 2>&1";
    (void)std::system(s.c_str());
  }
  fs::remove_all(profile);
  fs::remove(out);
  fs::remove(profile.string() + ".log");
  if (rc != 0 || dom.size() < 100)
    throw std::runtime_error("chromium failed (exit " + std::to_string(rc) + "; is Debian's chromium installed? build.sh "
                             "installs it): " + cmd + "\n" + log);
  return dom;
}

/// Attribute `name` of the tag starting at `pos` ("" when absent).
inline std::string attr(const std::string& s, std::size_t pos, const std::string& name) {
  const std::size_t end = s.find('>', pos);
  const std::string tag = s.substr(pos, end - pos);
  const std::string key = " " + name + "=\"";
  const auto a = tag.find(key);
  if (a == std::string::npos) return "";
  const auto b = tag.find('"', a + key.size());
  const std::string raw = tag.substr(a + key.size(), b - a - key.size());
  std::string v;  // entities back to text
  for (std::size_t i = 0; i < raw.size(); ++i) {
    bool done = false;
    for (const auto& [e, c] : {std::pair<const char*, char>{"&amp;", '&'}, {"&lt;", '<'}, {"&gt;", '>'}, {"&quot;", '"'}, {"&#39;", '\''}})
      if (raw.compare(i, std::strlen(e), e) == 0) {
        v += c;
        i += std::strlen(e) - 1;
        done = true;
        break;
      }
    if (!done) v += raw[i];
  }
  return v;
}

struct SeriesInfo {
  std::string kind;
  long points = -1, samples = -1;
  bool drawn = false;
};

struct SvgInfo {
  bool found = false;
  std::string text;  ///< the <svg>...</svg> element
  std::map<std::string, SeriesInfo> series;
  std::vector<std::map<std::string, std::string>> markers, spans, hlines;
  std::string rendered_size;
};

/// The <svg id="id"> element of a serialised DOM and what it holds.
inline SvgInfo svg_by_id(const std::string& dom, const std::string& id) {
  SvgInfo r;
  std::size_t p = 0;
  while ((p = dom.find("<svg", p)) != std::string::npos) {
    if (attr(dom, p, "id") == id) break;
    ++p;
  }
  if (p == std::string::npos) return r;
  r.found = true;
  const auto e = dom.find("</svg>", p);
  r.text = dom.substr(p, e - p);
  r.rendered_size = attr(r.text, 0, "data-rendered-size");
  for (std::size_t q = 0; (q = r.text.find("<g class=\"series\"", q)) != std::string::npos; ++q) {
    SeriesInfo si;
    si.kind = attr(r.text, q, "data-kind");
    const auto number = [](const std::string& v) { return v.empty() ? -1L : std::stol(v); };
    si.points = number(attr(r.text, q, "data-points"));
    si.samples = number(attr(r.text, q, "data-samples"));
    si.drawn = attr(r.text, q, "data-drawn") == "1";
    r.series[attr(r.text, q, "data-series")] = si;
  }
  const auto collect = [&](const std::string& open, std::vector<std::string> names,
                           std::vector<std::map<std::string, std::string>>& out) {
    for (std::size_t q = 0; (q = r.text.find(open, q)) != std::string::npos; ++q) {
      std::map<std::string, std::string> m;
      for (const auto& n : names) m[n] = attr(r.text, q, n);
      out.push_back(m);
    }
  };
  collect("<line class=\"marker\"", {"data-marker", "data-x"}, r.markers);
  collect("<rect class=\"span\"", {"data-span", "data-x0", "data-x1"}, r.spans);
  collect("<line class=\"hline\"", {"data-hline", "data-y"}, r.hlines);
  return r;
}

}  // namespace qcar::report::test
