// futurist: Draco decoding for KHR_draco_mesh_compression; see draco.h.
#include "futurist/cpp/draco.h"

#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <draco/compression/decode.h>

#include "futurist/src/vdb/ffi.rs.h"

namespace futurist {
namespace {

[[noreturn]] void fail(const std::string& why) { throw std::runtime_error(why); }

// Appends attribute `a`'s value at each of `points` points, converted to T
// with `n` components, as the bytes of T (little-endian on every target
// futurist builds for, as glTF's buffers are).
template <typename T>
void append_values(const draco::PointAttribute& a, uint32_t points, int n, rust::Vec<uint8_t>& out) {
  std::vector<T> value(static_cast<size_t>(n));
  uint8_t bytes[sizeof(T)];
  out.reserve(static_cast<size_t>(points) * n * sizeof(T));
  for (uint32_t p = 0; p < points; ++p) {
    const draco::AttributeValueIndex avi = a.mapped_index(draco::PointIndex(p));
    if (avi.value() >= a.size()) fail("point " + std::to_string(p) + " maps past its attribute's values");
    if (!a.ConvertValue<T>(avi, static_cast<int8_t>(n), value.data()))
      fail("a value of attribute " + std::to_string(a.unique_id()) + " does not convert to the accessor's type");
    for (int c = 0; c < n; ++c) {
      std::memcpy(bytes, &value[c], sizeof(T));
      for (uint8_t b : bytes) out.push_back(b);
    }
  }
}

void convert(const draco::PointAttribute& a, const DracoRequest& r, uint32_t points, rust::Vec<uint8_t>& out) {
  const int n = static_cast<int>(r.components);
  switch (r.component_type) {
    case 5120: return append_values<int8_t>(a, points, n, out);
    case 5121: return append_values<uint8_t>(a, points, n, out);
    case 5122: return append_values<int16_t>(a, points, n, out);
    case 5123: return append_values<uint16_t>(a, points, n, out);
    case 5125: return append_values<uint32_t>(a, points, n, out);
    case 5126: return append_values<float>(a, points, n, out);
    default: fail("component type " + std::to_string(r.component_type) + " is not a glTF component type");
  }
}

const draco::PointAttribute& attribute(const draco::Mesh& mesh, const DracoRequest& r) {
  const draco::PointAttribute* a = mesh.GetAttributeByUniqueId(r.unique_id);
  if (a == nullptr) fail("the stream has no attribute with unique id " + std::to_string(r.unique_id));
  if (a->num_components() != r.components)
    fail("attribute " + std::to_string(r.unique_id) + " has " + std::to_string(a->num_components()) +
         " components, its accessor " + std::to_string(r.components));
  if (!a->is_mapping_identity() && a->indices_map_size() < mesh.num_points())
    fail("attribute " + std::to_string(r.unique_id) + " maps fewer points than the mesh has");
  return *a;
}

DracoMesh decode(rust::Slice<const uint8_t> data, uint32_t points, uint32_t faces,
                 rust::Slice<const DracoRequest> requests) {
  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(data.data()), data.size());
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  if (!decoded.ok()) fail(decoded.status().error_msg_string());
  std::unique_ptr<draco::Mesh> mesh = std::move(decoded).value();
  if (!mesh) fail("the stream holds no mesh");
  if (mesh->num_points() != points)
    fail("it decodes to " + std::to_string(mesh->num_points()) + " points, its accessors count " +
         std::to_string(points));
  if (mesh->num_faces() != faces)
    fail("it decodes to " + std::to_string(mesh->num_faces()) + " triangles, its indices count " +
         std::to_string(faces));
  DracoMesh out;
  out.points = points;
  out.faces.reserve(static_cast<size_t>(faces) * 3);
  for (uint32_t f = 0; f < faces; ++f) {
    const draco::Mesh::Face& face = mesh->face(draco::FaceIndex(f));
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = face[k].value();
      if (v >= points) fail("triangle " + std::to_string(f) + " names point " + std::to_string(v));
      out.faces.push_back(v);
    }
  }
  for (const DracoRequest& r : requests) {
    DracoAttribute values;
    convert(attribute(*mesh, r), r, points, values.bytes);
    out.attributes.push_back(std::move(values));
  }
  return out;
}

}  // namespace

DracoMesh decode_draco(rust::Slice<const uint8_t> data, uint32_t points, uint32_t faces,
                       rust::Slice<const DracoRequest> requests) {
  try {
    return decode(data, points, faces, requests);
  } catch (const std::runtime_error&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw std::runtime_error("it needs more memory than there is");
  } catch (const std::exception& e) {
    throw std::runtime_error(e.what());
  } catch (...) {
    throw std::runtime_error("Draco failed");
  }
}

}  // namespace futurist
