#pragma once
// The viewer's page files, compiled in at build time (cmake/embed.cmake): viewer/index.html,
// viewer/viewer.js and three.js from npm (empty when the build did not find it).
namespace hmcrad::cli {
extern const char* const kViewerIndexHtml;
extern const char* const kViewerScript;
extern const char* const kThreeJs;
}  // namespace hmcrad::cli
