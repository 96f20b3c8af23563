// The ids of the resources the server creates (runs and studies; a bed's id is the hash of its
// content, api/hash.hpp).
#pragma once

#include <string>

namespace nscd::app {

/// 16 hex digits from a random source: ids are unguessable and carry no meaning (the order of
/// the runs is the store's insertion sequence, not their ids). Thread-safe.
std::string new_resource_id();

}  // namespace nscd::app
