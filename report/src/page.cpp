// HTML pages (see page.h).
#include "qcar/report/page.h"

#include <algorithm>

#include <fmt/format.h>

namespace qcar::report {
namespace {

std::string paragraphs(const std::string& text) {
  std::string o = "<p>";
  std::size_t i = 0;
  while (i < text.size()) {
    const auto j = text.find("\n\n", i);
    o += escape(text.substr(i, j == std::string::npos ? std::string::npos : j - i));
    if (j == std::string::npos) break;
    o += "</p><p>";
    i = j + 2;
  }
  return o + "</p>";
}

const char* kStyle =
    "body{font-family:'DejaVu Sans',Arial,sans-serif;font-size:15px;line-height:1.4;margin:1.5em auto;"
    "max-width:1000px;padding:0 1em;color:#222}"
    "h1{font-size:1.6em}h2{font-size:1.3em;margin-top:1.8em;border-bottom:1px solid #ccc}h3{font-size:1.1em}"
    "table{border-collapse:collapse;margin:0.8em 0;font-size:13.5px}td,th{border:1px solid #bbb;padding:3px 7px;"
    "text-align:right;vertical-align:top}th{background:#eee}td.l,th.l{text-align:left}"
    "pre{background:#f6f6f6;border:1px solid #ddd;padding:0.6em;overflow-x:auto;font-size:12px}"
    "figure.qcar-figure{margin:1.2em 0;padding:0.4em;border:1px solid #ddd;background:#fff}"
    "figure.qcar-figure svg{display:block;max-width:100%;height:auto}"
    "figcaption{font-size:13.5px;color:#333;margin:0.3em 0.4em}figcaption p{margin:0.3em 0}"
    "nav ul{columns:2;font-size:14px}code{font-size:13px}";

// Marks the series the browser laid out with a non-empty box, and counts the plots drawn.
const char* kScript =
    "<script>window.addEventListener('load',function(){var n=0;"
    "document.querySelectorAll('svg.qcar-plot').forEach(function(s){var b=s.getBoundingClientRect();"
    "var drawn=0;s.querySelectorAll('g.series').forEach(function(g){var r=g.getBBox();"
    "if(r.width>0||r.height>0){g.setAttribute('data-drawn','1');drawn++;}else g.setAttribute('data-drawn','0');});"
    "s.setAttribute('data-rendered-size',Math.round(b.width)+'x'+Math.round(b.height));"
    "if(b.width>100&&b.height>100&&drawn>0)n++;});"
    "document.body.setAttribute('data-rendered-plots',String(n));});</script>\n";

}  // namespace

Page::Page(std::string title) : title_(std::move(title)) {}

Page& Page::heading(const std::string& text, int level, const std::string& id) {
  level = std::clamp(level, 2, 4);
  const std::string anchor = id.empty() ? fmt::format("s{}", toc_.size() + 1) : id;
  body_ += fmt::format("<h{0} id=\"{1}\">{2}</h{0}>\n", level, escape(anchor), escape(text));
  if (level == 2) toc_.push_back(fmt::format("<li><a href=\"#{}\">{}</a></li>", escape(anchor), escape(text)));
  return *this;
}

Page& Page::paragraph(const std::string& text) {
  body_ += paragraphs(text) + "\n";
  return *this;
}

Page& Page::html(const std::string& fragment) {
  body_ += fragment + "\n";
  return *this;
}

Page& Page::pre(const std::string& text, const std::string& id) {
  body_ += fmt::format("<pre{}>{}</pre>\n", id.empty() ? "" : " id=\"" + escape(id) + "\"", escape(text));
  return *this;
}

Page& Page::table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows,
                  const std::string& id) {
  std::string t = id.empty() ? "<table>" : "<table id=\"" + escape(id) + "\">";
  t += "<tr>";
  for (std::size_t i = 0; i < header.size(); ++i)
    t += fmt::format("<th{}>{}</th>", i == 0 ? " class=\"l\"" : "", escape(header[i]));
  t += "</tr>\n";
  for (const auto& r : rows) {
    t += "<tr>";
    for (std::size_t i = 0; i < r.size(); ++i) {
      // Numbers right-aligned (digits line up), words left.
      const bool number = !r[i].empty() && r[i].find_first_not_of("0123456789+-.eE% ") == std::string::npos;
      t += fmt::format("<td{}>{}</td>", i == 0 || !number ? " class=\"l\"" : "", escape(r[i]));
    }
    t += "</tr>\n";
  }
  body_ += t + "</table>\n";
  return *this;
}

Page& Page::facts(const std::vector<std::pair<std::string, std::string>>& kv, const std::string& id) {
  std::string t = id.empty() ? "<table class=\"facts\">" : "<table class=\"facts\" id=\"" + escape(id) + "\">";
  for (const auto& [k, v] : kv)
    t += fmt::format("<tr><th class=\"l\">{}</th><td class=\"l\">{}</td></tr>\n", escape(k), escape(v));
  body_ += t + "</table>\n";
  return *this;
}

Page& Page::figure(const Plot& plot, const std::string& caption) {
  body_ += fmt::format("<figure class=\"qcar-figure\" id=\"figure-{0}\" data-figure=\"{0}\">\n{1}\n<figcaption>{2}</figcaption>"
                       "</figure>\n",
                       escape(plot.id()), plot.svg(), paragraphs(caption));
  return *this;
}

std::string Page::render() const {
  std::string h = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<meta name=\"viewport\" "
                  "content=\"width=device-width, initial-scale=1\">\n<title>" +
                  escape(title_) + "</title>\n<style>" + kStyle + "</style></head>\n<body>\n<h1>" + escape(title_) +
                  "</h1>\n";
  if (toc_.size() > 2) {
    h += "<nav><ul>";
    for (const auto& t : toc_) h += t;
    h += "</ul></nav>\n";
  }
  return h + body_ + kScript + "</body></html>\n";
}

}  // namespace qcar::report
