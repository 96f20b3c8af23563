// Beds for the server tests, from a translation unit of their own: the engine's headers bring
// Eigen, whose parameter names httplib's <resolv.h> turns into a macro (`_res`), so
// server_test.cpp, which includes httplib.h first, cannot include them.
#pragma once

#include <cstdint>
#include <string>

namespace nscd::testing {

/// The bed document (api/bed_document.hpp) of a rain of `grains` free grains, `width` D wide,
/// as `granular bed` writes it.
std::string rained_bed_document(int grains, double width, std::uint64_t seed);

/// The bed document of the rain that the run parameters `params_json` (a POST /runs body)
/// prepare, exactly as the run prepares it; empty if they are invalid.
std::string bed_document_of_run(const std::string& params_json);

}  // namespace nscd::testing
