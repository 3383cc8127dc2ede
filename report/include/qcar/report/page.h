#pragma once
// An HTML page of qcar::report: title, sections, paragraphs, preformatted
// text, tables and captioned figures (inline SVG from plot.h), one
// self-contained file (no external file, script, font or style sheet).
//
// Each figure is <figure class="qcar-figure" id="figure-ID" data-figure="ID">
// holding the plot's <svg id="ID"> and a <figcaption>. A small inline script
// marks, once the page is laid out, every series that the browser drew with
// a non-empty box (data-drawn="1") and counts the drawn plots on <body
// data-rendered-plots="N">: what the headless-Chromium tests read back.

#include <string>
#include <vector>

#include "qcar/report/plot.h"

namespace qcar::report {

class Page {
 public:
  explicit Page(std::string title);

  Page& heading(const std::string& text, int level = 2, const std::string& id = {});
  Page& paragraph(const std::string& text);                 ///< escaped
  Page& html(const std::string& fragment);                  ///< as given (caller escapes)
  Page& pre(const std::string& text, const std::string& id = {});
  Page& table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows,
              const std::string& id = {});
  /// Key/value facts as a two-column table.
  Page& facts(const std::vector<std::pair<std::string, std::string>>& kv, const std::string& id = {});
  /// A figure: the plot and its caption (escaped; blank lines start new paragraphs).
  Page& figure(const Plot& plot, const std::string& caption);

  std::string render() const;

 private:
  std::string title_;
  std::string body_;
  std::vector<std::string> toc_;  ///< (id, text) of level-2 headings, as "<a href>" items
};

}  // namespace qcar::report
