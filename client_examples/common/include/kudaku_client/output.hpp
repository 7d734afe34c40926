// Writing a client's summary (JSON text) to the file its --json option names, or to stdout for
// "-", as every client's --json does.
#pragma once

#include <string>

namespace kudaku::client {

/// Writes `text` to stdout (flushed) when `path` is "-", else to the file `path`. Returns false,
/// after logging "cannot write the JSON summary to 'PATH'", when the file cannot be written.
bool write_summary(const std::string& path, const std::string& text);

}  // namespace kudaku::client
