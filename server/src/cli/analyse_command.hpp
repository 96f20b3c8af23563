// granular analyse: the texture analysis and the onset criterion applied to any HDF5 file in
// the layout of SPEC section 5 (this program's run files, or another code's tilt written in
// that layout), so that two engines are compared by one criterion and one analysis.
#pragma once

namespace nscd::cli {

/// argv[0] is "analyse". Returns the process's exit code.
int analyse_command(int argc, char** argv);

}  // namespace nscd::cli
