#pragma once
// What a results file records about the process that wrote it (/provenance, docs/results-format.md):
// the program's version and source revision, the command line, the time and the hosts. None of it is
// part of the answer, which is bit-identical however and wherever it was computed.
#include <string>

namespace hmcrad {

// Remembered once by main(); the results writer stores it. Arguments are joined with spaces, those
// holding a space or quote are single-quoted as a shell would need them.
void record_command_line(int argc, const char* const* argv);
const std::string& recorded_command_line();

std::string source_revision();  // `git describe` of the tree it was built from ("VERSION-unknown" outside git)
std::string utc_timestamp();    // now, ISO 8601 UTC to the second: 2026-01-31T12:00:00Z
std::string host_name();

}  // namespace hmcrad
