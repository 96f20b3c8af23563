#include "nscd/api/version.hpp"

namespace nscd::api {

std::string program_version() {
  return "granular-texture " GRANULAR_VERSION;
}

}  // namespace nscd::api
