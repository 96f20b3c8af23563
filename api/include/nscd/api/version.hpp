// The program's version: in /healthz, in every run file and checkpoint, in a backup's manifest.
#pragma once

#include <string>

namespace nscd::api {

/// "granular-texture <the project's version>".
std::string program_version();

}  // namespace nscd::api
