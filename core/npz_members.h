#pragma once
// Selective .npz reading (implemented in core/npy.cc next to ReadNpz).
#include <set>
#include <string>

#include "core/npy.h"

namespace paw4d {

// Only the members named in `keys` (all when empty); the others are skipped unparsed. For archives
// that also hold arrays this reader cannot decode (numpy string or pickled object arrays, as in
// PFERD's KP2D files). Keys that the archive lacks are simply absent from the result.
NpzArchive ReadNpzMembers(const fs::path& path, const std::set<std::string>& keys);

}  // namespace paw4d
