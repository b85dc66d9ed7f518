// See vdb.h. Inputs (indices in range, finite coordinates, positive voxel
// size) are validated in Rust before any call reaches this file.
#include "futurist/cpp/vdb.h"
#include "futurist/src/vdb/ffi.rs.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/ChangeBackground.h>
#include <openvdb/tools/Composite.h>
#include <openvdb/tools/LevelSetTracker.h>
#include <openvdb/tools/VolumeAdvect.h>
#include <openvdb/tools/LevelSetMeasure.h>
#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/LevelSetRebuild.h>
#include <openvdb/tools/ParticlesToLevelSet.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include <atomic>
#include <mutex>
#include <stdexcept>
#include <string>

namespace futurist {

struct GridImpl {
  openvdb::FloatGrid::Ptr ptr;
};
Grid::Grid() : impl(std::make_unique<GridImpl>()) {}
Grid::~Grid() = default;

namespace {

void init_once() {
  static std::once_flag flag;
  std::call_once(flag, [] { openvdb::initialize(); });
}

// MeshDataAdapter over the Rust slices: no copy of the triangle soup.
struct SliceMesh {
  rust::Slice<const float> pts;
  rust::Slice<const uint32_t> tris;
  double inv_voxel;
  size_t polygonCount() const { return tris.size() / 3; }
  size_t pointCount() const { return pts.size() / 3; }
  size_t vertexCount(size_t) const { return 3; }
  void getIndexSpacePoint(size_t n, size_t v, openvdb::Vec3d& pos) const {
    const size_t p = size_t(tris[n * 3 + v]) * 3;
    pos = openvdb::Vec3d(pts[p] * inv_voxel, pts[p + 1] * inv_voxel, pts[p + 2] * inv_voxel);
  }
};

openvdb::math::Transform::Ptr make_transform(double voxel_size) {
  if (!(voxel_size > 0.0)) throw std::invalid_argument("voxel size must be positive");
  return openvdb::math::Transform::createLinearTransform(voxel_size);
}

std::unique_ptr<Grid> wrap(openvdb::FloatGrid::Ptr g) {
  if (!g) throw std::runtime_error("OpenVDB returned no grid");
  auto out = std::make_unique<Grid>();
  out->impl->ptr = std::move(g);
  return out;
}

}  // namespace

namespace {
// OpenVDB's interrupter, reporting to Rust's Progress. meshToVolume asks once
// per triangle while voxelising (the first 30% of its work), then at its
// milestones (30, 45, 50, 54, 94, 99%). Interrupts when the job was
// cancelled; the Rust side then returns Error::Cancelled.
class Meter final : public openvdb::util::NullInterrupter {
 public:
  Meter(const Progress& progress, size_t polygons)
      : progress_(progress), polygons_(double(std::max<size_t>(polygons, 1))) {}
  bool wasInterrupted(int percent = -1) override {
    if (percent >= 0) {
      progress_.within(float(percent) / 100.0f);
    } else {
      const uint64_t c = calls_.fetch_add(1, std::memory_order_relaxed) + 1;
      if ((c & 1023) == 0) progress_.within(float(0.3 * std::min(1.0, double(c) / polygons_)));
    }
    return progress_.cancelled();
  }

 private:
  const Progress& progress_;
  const double polygons_;
  std::atomic<uint64_t> calls_{0};
};
}  // namespace

std::unique_ptr<Grid> mesh_to_level_set(rust::Slice<const float> points,
                                        rust::Slice<const uint32_t> triangles,
                                        double voxel_size, float half_width,
                                        const Progress& progress) {
  init_once();
  auto xform = make_transform(voxel_size);
  SliceMesh mesh{points, triangles, 1.0 / voxel_size};
  Meter meter(progress, mesh.polygonCount());
  auto grid = openvdb::tools::meshToVolume<openvdb::FloatGrid>(meter, mesh, *xform, half_width,
                                                               half_width, 0);
  progress.within(1.0f);
  grid->setGridClass(openvdb::GRID_LEVEL_SET);
  return wrap(grid);
}

std::unique_ptr<Grid> mesh_to_shell(rust::Slice<const float> points,
                                    rust::Slice<const uint32_t> triangles,
                                    double voxel_size, float half_width,
                                    float shell_radius, const Progress& progress) {
  init_once();
  auto xform = make_transform(voxel_size);
  SliceMesh mesh{points, triangles, 1.0 / voxel_size};
  const float band = half_width + shell_radius / float(voxel_size);
  Meter meter(progress, mesh.polygonCount());
  auto grid = openvdb::tools::meshToVolume<openvdb::FloatGrid>(
      meter, mesh, *xform, band, band, openvdb::tools::UNSIGNED_DISTANCE_FIELD);
  progress.within(1.0f);
  // |d| - r is the signed distance to the surface thickened by r.
  const float r = shell_radius;
  const float background = half_width * float(voxel_size);
  for (auto it = grid->tree().beginValueOn(); it; ++it) {
    float v = *it - r;
    if (v > background) v = background;
    it.setValue(v);
  }
  openvdb::tools::changeBackground(grid->tree(), background);
  grid->setGridClass(openvdb::GRID_LEVEL_SET);
  openvdb::tools::pruneLevelSet(grid->tree());
  return wrap(grid);
}

std::unique_ptr<Grid> deep_copy(const Grid& grid) { return wrap(grid.impl->ptr->deepCopy()); }

std::unique_ptr<Grid> rebuild(const Grid& grid, float isovalue, float half_width) {
  auto g = openvdb::tools::levelSetRebuild(*grid.impl->ptr, isovalue, half_width);
  g->setGridClass(openvdb::GRID_LEVEL_SET);
  return wrap(g);
}

std::unique_ptr<Grid> rebuild_at(const Grid& grid, double voxel_size, float half_width) {
  auto xform = make_transform(voxel_size);
  auto g = openvdb::tools::levelSetRebuild(*grid.impl->ptr, 0.0f, half_width, xform.get());
  g->setGridClass(openvdb::GRID_LEVEL_SET);
  return wrap(g);
}

namespace {
// The quadratic B-spline's three weights at offset t in [-0.5, 0.5] from the
// nearest sample: C1 across cells, and exact for linear fields.
inline void spline_weights(double t, double w[3]) {
  w[0] = 0.5 * (0.5 - t) * (0.5 - t);
  w[1] = 0.75 - t * t;
  w[2] = 0.5 * (0.5 + t) * (0.5 + t);
}
}  // namespace

// Each fine voxel belongs to the one source voxel nearest its centre and is
// the quadratic B-spline of the 27 source voxels around that one. Only
// source voxels within `reach` of the zero crossing can give a fine voxel
// within the fine band (a 1-Lipschitz source varies by at most sqrt(3)
// source voxels across the stencil).
std::unique_ptr<Grid> resample_level_set(const Grid& grid, double voxel_size, float half_width) {
  const auto& src = *grid.impl->ptr;
  auto out = openvdb::createLevelSet<openvdb::FloatGrid>(voxel_size, half_width);
  const double coarse = src.voxelSize()[0];
  const float background = out->background();
  const float reach = background + float(std::sqrt(3.0) * coarse);
  const double ratio = coarse / voxel_size;
  const auto source = src.getConstAccessor();
  auto acc = out->getAccessor();
  for (auto it = src.tree().cbeginValueOn(); it; ++it) {
    if (!it.isVoxelValue() || std::abs(*it) >= reach) continue;
    const auto c = it.getCoord();
    double v[3][3][3];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        for (int d = 0; d < 3; ++d) v[a][b][d] = source.getValue(c.offsetBy(a - 1, b - 1, d - 1));
    openvdb::Coord lo, hi;
    for (int k = 0; k < 3; ++k) {
      lo[k] = int32_t(std::ceil((c[k] - 0.5) * ratio));
      hi[k] = int32_t(std::ceil((c[k] + 0.5) * ratio)) - 1;
    }
    double wx[3], wy[3], wz[3];
    for (int32_t x = lo[0]; x <= hi[0]; ++x) {
      spline_weights(x / ratio - c[0], wx);
      for (int32_t y = lo[1]; y <= hi[1]; ++y) {
        spline_weights(y / ratio - c[1], wy);
        for (int32_t z = lo[2]; z <= hi[2]; ++z) {
          spline_weights(z / ratio - c[2], wz);
          double sum = 0.0;
          for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b)
              for (int d = 0; d < 3; ++d) sum += wx[a] * wy[b] * wz[d] * v[a][b][d];
          if (std::abs(sum) < background) acc.setValueOn(openvdb::Coord(x, y, z), float(sum));
        }
      }
    }
  }
  // The band is closed around every inside region: the flood gives the
  // inactive voxels and tiles their sides.
  openvdb::tools::signedFloodFill(out->tree());
  openvdb::tools::pruneLevelSet(out->tree());
  return wrap(out);
}

// Polynomial smooth minimum of two signed distances over the union of their
// bands (inactive values are +/- background, so the sign is right everywhere).
void smooth_union(Grid& a, const Grid& b, float radius) {
  auto& ga = *a.impl->ptr;
  const auto& gb = *b.impl->ptr;
  ga.tree().topologyUnion(gb.tree());
  auto acc = gb.getConstAccessor();
  const float k = radius;
  for (auto it = ga.tree().beginValueOn(); it; ++it) {
    const float va = *it;
    const float vb = acc.getValue(it.getCoord());
    float v = std::min(va, vb);
    if (k > 0.0f) {
      const float h = std::max(k - std::abs(va - vb), 0.0f) / k;
      v -= h * h * k * 0.25f;
    }
    it.setValue(v);
  }
}

namespace {
struct SphereList {
  rust::Slice<const float> c;
  rust::Slice<const float> r;
  using PosType = openvdb::Vec3R;
  size_t size() const { return r.size(); }
  void getPos(size_t n, openvdb::Vec3R& xyz) const { xyz = openvdb::Vec3R(c[3 * n], c[3 * n + 1], c[3 * n + 2]); }
  void getPosRad(size_t n, openvdb::Vec3R& xyz, openvdb::Real& rad) const {
    getPos(n, xyz);
    rad = r[n];
  }
};
}  // namespace

std::unique_ptr<Grid> spheres_to_level_set(rust::Slice<const float> centres, rust::Slice<const float> radii,
                                           double voxel_size, float half_width) {
  init_once();
  auto grid = openvdb::createLevelSet<openvdb::FloatGrid>(voxel_size, half_width);
  openvdb::tools::ParticlesToLevelSet<openvdb::FloatGrid> raster(*grid);
  raster.setRmin(0.5);
  SphereList list{centres, radii};
  raster.rasterizeSpheres(list);
  raster.finalize(true);
  grid->setGridClass(openvdb::GRID_LEVEL_SET);
  return wrap(grid);
}

void offset_level_set(Grid& grid, float amount) {
  auto& g = *grid.impl->ptr;
  const float outside = g.background() - amount;
  if (!(outside > 0.0f)) throw std::invalid_argument("offset wider than the narrow band");
  for (auto it = g.tree().beginValueOn(); it; ++it) it.setValue(*it - amount);
  openvdb::tools::changeAsymmetricLevelSetBackground(g.tree(), outside, -(outside + 2.0f * amount));
}

void active_voxels(const Grid& grid, int32_t dilation, rust::Vec<int32_t>& ijk) {
  openvdb::BoolTree tree(grid.impl->ptr->tree(), false, openvdb::TopologyCopy());
  if (dilation > 0) {
    openvdb::tools::dilateActiveValues(tree, dilation, openvdb::tools::NN_FACE_EDGE,
                                       openvdb::tools::IGNORE_TILES);
  }
  ijk.reserve(tree.activeVoxelCount() * 3);
  for (auto it = tree.cbeginValueOn(); it; ++it) {
    if (!it.isVoxelValue()) continue;  // narrow bands have no active tiles
    const auto c = it.getCoord();
    ijk.push_back(c.x());
    ijk.push_back(c.y());
    ijk.push_back(c.z());
  }
}

void advect(Grid& grid, rust::Slice<const int32_t> ijk, rust::Slice<const float> velocity, double dt) {
  auto& g = *grid.impl->ptr;
  auto vel = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.0f));
  vel->setTransform(g.transform().copy());
  auto acc = vel->getAccessor();
  for (size_t i = 0; i + 2 < ijk.size(); i += 3) {
    acc.setValue(openvdb::Coord(ijk[i], ijk[i + 1], ijk[i + 2]),
                 openvdb::Vec3s(velocity[i], velocity[i + 1], velocity[i + 2]));
  }
  // One semi-Lagrangian step (each voxel takes the value found back along its
  // velocity, trilinear), then one renormalisation pass and the band trimmed
  // to its width. Unconditionally stable, so a sub-step of two voxels is one
  // step, where LevelSetAdvection's TVD-RK2 took four CFL-limited ones of
  // two stencil passes each. Measured on a translating sphere stretched to
  // twice its volume: the volume within 1.6% of exact (TVD-RK2 with
  // third-order upwinding lost 2.2%), the lag within 0.15 voxel (it
  // overshot by up to 0.9), at half the time on CesiumMan.
  openvdb::tools::VolumeAdvection<openvdb::Vec3SGrid> adv(*vel);
  adv.setIntegrator(openvdb::tools::Scheme::SEMI);
  auto out = adv.advect<openvdb::FloatGrid, openvdb::tools::Sampler<1, false>>(g, dt);
  out->setGridClass(openvdb::GRID_LEVEL_SET);
  openvdb::tools::LevelSetTracker<openvdb::FloatGrid> tracker(*out);
  tracker.setSpatialScheme(openvdb::math::FIRST_BIAS);
  tracker.setTemporalScheme(openvdb::math::TVD_RK1);
  tracker.setNormCount(1);
  tracker.normalize();
  tracker.prune();
  grid.impl->ptr = out;
}

void renormalise(Grid& grid, int32_t passes, rust::Slice<const int32_t> corners, int32_t cell) {
  // The band trimmed to its width first (voxels past it inactive, with
  // their side), then renormalisation passes of the level-set tracker
  // (first-order upwind, forward Euler, as after an advection step) over
  // the active voxels of the cubes of `cell` voxels at `corners` only, then
  // the band trimmed again and pruned.
  if (corners.size() % 3 != 0 || cell < 1) throw std::invalid_argument("bad cubes to renormalise");
  auto& tree = grid.impl->ptr->tree();
  openvdb::tools::LevelSetTracker<openvdb::FloatGrid> tracker(*grid.impl->ptr);
  tracker.setSpatialScheme(openvdb::math::FIRST_BIAS);
  tracker.setTemporalScheme(openvdb::math::TVD_RK1);
  tracker.setNormCount(passes);
  tracker.prune();
  using Mask = openvdb::FloatTree::ValueConverter<openvdb::ValueMask>::Type;
  Mask mask(false);
  for (size_t k = 0; k < corners.size(); k += 3) {
    const openvdb::Coord lo(corners[k], corners[k + 1], corners[k + 2]);
    mask.denseFill(openvdb::CoordBBox(lo, lo.offsetBy(cell - 1)), true, true);
  }
  mask.topologyIntersection(tree);
  tracker.normalize(&mask);
  tracker.prune();
}

void csg_union(Grid& a, Grid& b) { openvdb::tools::csgUnion(*a.impl->ptr, *b.impl->ptr, true); }
void csg_difference(Grid& a, Grid& b) { openvdb::tools::csgDifference(*a.impl->ptr, *b.impl->ptr, true); }
void csg_intersection(Grid& a, Grid& b) { openvdb::tools::csgIntersection(*a.impl->ptr, *b.impl->ptr, true); }

double voxel_size(const Grid& grid) { return grid.impl->ptr->voxelSize()[0]; }
float half_width(const Grid& grid) {
  return grid.impl->ptr->background() / float(grid.impl->ptr->voxelSize()[0]);
}
uint64_t active_voxel_count(const Grid& grid) { return grid.impl->ptr->activeVoxelCount(); }
uint64_t memory_usage(const Grid& grid) { return grid.impl->ptr->memUsage(); }

double level_set_volume(const Grid& grid) {
  if (grid.impl->ptr->activeVoxelCount() == 0) return 0.0;
  return openvdb::tools::levelSetVolume(*grid.impl->ptr, true);
}
double level_set_area(const Grid& grid) {
  if (grid.impl->ptr->activeVoxelCount() == 0) return 0.0;
  return openvdb::tools::levelSetArea(*grid.impl->ptr, true);
}

void volume_to_mesh(const Grid& grid, double isovalue, double adaptivity,
                    rust::Vec<float>& points, rust::Vec<uint32_t>& triangles,
                    rust::Vec<uint32_t>& quads) {
  std::vector<openvdb::Vec3s> pts;
  std::vector<openvdb::Vec3I> tris;
  std::vector<openvdb::Vec4I> qs;
  openvdb::tools::volumeToMesh(*grid.impl->ptr, pts, tris, qs, isovalue, adaptivity, true);
  points.reserve(pts.size() * 3);
  for (const auto& p : pts) {
    points.push_back(p.x());
    points.push_back(p.y());
    points.push_back(p.z());
  }
  triangles.reserve(tris.size() * 3);
  for (const auto& t : tris) {
    triangles.push_back(t.x());
    triangles.push_back(t.y());
    triangles.push_back(t.z());
  }
  quads.reserve(qs.size() * 4);
  for (const auto& q : qs) {
    quads.push_back(q.x());
    quads.push_back(q.y());
    quads.push_back(q.z());
    quads.push_back(q.w());
  }
}

void write_vdb(const Grid& grid, rust::Str path, rust::Str name) {
  init_once();
  auto copy = grid.impl->ptr->deepCopy();
  copy->setName(std::string(name));
  openvdb::io::File file{std::string(path)};
  openvdb::GridPtrVec grids{copy};
  file.write(grids);
  file.close();
}

void sample_world(const Grid& grid, rust::Slice<const float> points, rust::Vec<float>& values) {
  const auto& g = *grid.impl->ptr;
  const auto source = g.getConstAccessor();  // the sampler holds a reference to it
  openvdb::tools::GridSampler<openvdb::FloatGrid::ConstAccessor, openvdb::tools::BoxSampler> sampler(
      source, g.transform());
  values.reserve(points.size() / 3);
  for (size_t i = 0; i + 2 < points.size(); i += 3) {
    values.push_back(sampler.wsSample(openvdb::Vec3R(points[i], points[i + 1], points[i + 2])));
  }
}

std::unique_ptr<Grid> read_vdb(rust::Str path) {
  init_once();
  openvdb::io::File file{std::string(path)};
  file.open();
  openvdb::GridPtrVecPtr grids = file.getGrids();
  file.close();
  for (auto& base : *grids) {
    if (auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(base)) {
      if (g->getGridClass() != openvdb::GRID_LEVEL_SET) continue;
      return wrap(g);
    }
  }
  throw std::runtime_error("no float level-set grid in the file");
}

size_t leaf_count(const Grid& grid) { return grid.impl->ptr->tree().leafCount(); }

void copy_leaves(const Grid& grid, rust::Slice<int32_t> origins, rust::Slice<float> values,
                 rust::Slice<uint64_t> active) {
  using Leaf = openvdb::FloatTree::LeafNodeType;
  using Word = openvdb::util::NodeMask<3>::Word;
  constexpr size_t WORDS = Leaf::SIZE / 64;
  std::vector<const Leaf*> leaves;
  const auto& tree = grid.impl->ptr->tree();
  leaves.reserve(tree.leafCount());
  tree.getNodes(leaves);
  if (origins.size() != leaves.size() * 3 || values.size() != leaves.size() * Leaf::SIZE ||
      active.size() != leaves.size() * WORDS) {
    throw std::invalid_argument("leaf arrays do not match the tree's leaf count");
  }
  tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size(), 64), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t n = r.begin(); n != r.end(); ++n) {
      const auto o = leaves[n]->origin();
      origins[3 * n] = o.x();
      origins[3 * n + 1] = o.y();
      origins[3 * n + 2] = o.z();
      const float* v = leaves[n]->buffer().data();
      std::copy(v, v + Leaf::SIZE, values.data() + n * Leaf::SIZE);
      const auto& mask = leaves[n]->getValueMask();
      for (size_t w = 0; w < WORDS; ++w) active[n * WORDS + w] = mask.template getWord<Word>(w);
    }
  });
}

void inside_at(const Grid& grid, rust::Slice<const int32_t> ijk, rust::Vec<uint8_t>& inside) {
  auto acc = grid.impl->ptr->getConstAccessor();
  inside.reserve(ijk.size() / 3);
  for (size_t i = 0; i + 2 < ijk.size(); i += 3) {
    inside.push_back(acc.getValue(openvdb::Coord(ijk[i], ijk[i + 1], ijk[i + 2])) < 0.0f ? 1 : 0);
  }
}

void set_values(Grid& grid, rust::Slice<const int32_t> tile_origins,
                rust::Slice<const float> tile_values, rust::Slice<const int32_t> ijk,
                rust::Slice<const float> values, rust::Slice<const uint8_t> active) {
  auto& g = *grid.impl->ptr;
  if (tile_origins.size() != 3 * tile_values.size() || ijk.size() != 3 * values.size() ||
      active.size() != values.size()) {
    throw std::invalid_argument("write-back arrays of different lengths");
  }
  // Level 1: a tile of the lowest internal node, one leaf's 8^3 voxels.
  for (size_t n = 0; n < tile_values.size(); ++n) {
    const openvdb::Coord o(tile_origins[3 * n], tile_origins[3 * n + 1], tile_origins[3 * n + 2]);
    g.tree().addTile(1, o, tile_values[n], false);
  }
  {
    auto acc = g.getAccessor();
    for (size_t n = 0; n < values.size(); ++n) {
      const openvdb::Coord c(ijk[3 * n], ijk[3 * n + 1], ijk[3 * n + 2]);
      if (active[n]) {
        acc.setValueOn(c, values[n]);
      } else {
        acc.setValueOff(c, values[n]);
      }
    }
  }
  openvdb::tools::pruneLevelSet(g.tree());
}

std::unique_ptr<Grid> empty_level_set(double voxel_size, float half_width) {
  init_once();
  return wrap(openvdb::createLevelSet<openvdb::FloatGrid>(voxel_size, half_width));
}

void add_leaves(Grid& grid, rust::Slice<const int32_t> origins, rust::Slice<const float> values,
                rust::Slice<const uint64_t> active) {
  using Leaf = openvdb::FloatTree::LeafNodeType;
  using Word = openvdb::util::NodeMask<3>::Word;
  constexpr size_t WORDS = Leaf::SIZE / 64;
  const size_t n = origins.size() / 3;
  if (origins.size() != n * 3 || values.size() != n * Leaf::SIZE || active.size() != n * WORDS) {
    throw std::invalid_argument("leaf arrays of different lengths");
  }
  auto& tree = grid.impl->ptr->tree();
  const float background = tree.background();
  std::vector<std::unique_ptr<Leaf>> made(n);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 64), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t k = r.begin(); k != r.end(); ++k) {
      const openvdb::Coord o(origins[3 * k], origins[3 * k + 1], origins[3 * k + 2]);
      auto leaf = std::make_unique<Leaf>(o, background, false);
      float* v = leaf->buffer().data();
      std::copy(values.data() + k * Leaf::SIZE, values.data() + (k + 1) * Leaf::SIZE, v);
      auto& mask = leaf->getValueMask();
      for (size_t w = 0; w < WORDS; ++w) mask.template getWord<Word>(w) = active[k * WORDS + w];
      // Inactive values are the background, whatever was passed.
      for (auto it = mask.beginOff(); it; ++it) v[it.pos()] = background;
      made[k] = std::move(leaf);
    }
  });
  // Linked in one by one (pointer moves). A leaf added where one is would
  // replace it, so each must be the first at its origin.
  auto acc = grid.impl->ptr->getAccessor();
  for (auto& leaf : made) {
    if (acc.probeConstLeaf(leaf->origin()) != nullptr) {
      throw std::invalid_argument("two leaves at one origin");
    }
    acc.addLeaf(leaf.release());
  }
}

void seal_band(Grid& grid) {
  // The band is closed around every inside region: the flood gives the
  // inactive voxels and tiles their sides.
  openvdb::tools::signedFloodFill(grid.impl->ptr->tree());
  openvdb::tools::pruneLevelSet(grid.impl->ptr->tree());
}

rust::String openvdb_version() { return rust::String(openvdb::getLibraryVersionString()); }

}  // namespace futurist
