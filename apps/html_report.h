// The HTML report of a finished run: fusemap carries report/fusemap_report.py inside the
// binary and runs it with the system Python, so an installed fusemap needs no source tree.
#pragma once

#include <string>

namespace fusemap::app {

/// Writes OUT_DIR/report.html and OUT_DIR/plots/*.png from the outputs of `fusemap run` in
/// OUT_DIR by running the embedded script with /usr/bin/python3. Throws fusemap::Error with the
/// script's message (naming the missing or malformed file) when it fails, and one naming the
/// package to install when python3 or matplotlib is missing.
void WriteHtmlReport(const std::string& out_dir);

}  // namespace fusemap::app
