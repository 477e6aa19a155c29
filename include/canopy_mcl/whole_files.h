// Files that appear whole or not at all: each written aside, flushed to the disk and checked,
// then all renamed into place in the order given (the last one's presence says the set is
// complete). A failure removes what was written aside and names the path and the OS's reason.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace canopy_mcl {

// (path, contents) pairs; throws FileError ("cannot write PATH: No space left on device").
void writeWholeFiles(const std::vector<std::pair<std::string, std::string>>& files);

}  // namespace canopy_mcl
