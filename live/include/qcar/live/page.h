#pragma once
// The live page (live/page/live.html, embedded at build time): one
// self-contained file of HTML and script that qcar-live serves at "/".
namespace qcar::live {
const char* live_page();
}  // namespace qcar::live
