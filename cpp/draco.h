// futurist: the thin C++ shim over Google's Draco decoder (KHR_draco_mesh_compression).
// Glue only: the decoding is Draco's own. Every failure, including any
// exception Draco or the standard library throws on hostile bytes, leaves as
// a std::runtime_error, which the bridge turns into an Err.
#pragma once
#include <cstdint>
#include "rust/cxx.h"

namespace futurist {

struct DracoRequest;
struct DracoMesh;

// Decodes the Draco mesh in `data`. It must have exactly `points` points and
// `faces` triangles (the glTF accessors' counts, checked before anything is
// copied); each request names an attribute by its unique id and the glTF
// component type (5120..5126) and component count to convert it to.
DracoMesh decode_draco(rust::Slice<const uint8_t> data, uint32_t points, uint32_t faces,
                       rust::Slice<const DracoRequest> requests);

}  // namespace futurist
