// futurist: the thin C++ shim over OpenVDB. Glue only: every algorithm here is
// OpenVDB's own (openvdb::tools), every function that can throw is declared
// `Result<T>` on the Rust side so an exception becomes an Err, never an abort.
#pragma once
#include <memory>
#include <cstdint>
#include "rust/cxx.h"

namespace futurist {

// Opaque narrow-band level set (openvdb::FloatGrid, class LEVEL_SET), pimpl
// so that this header needs no OpenVDB include.
struct GridImpl;
struct Grid {
  Grid();
  ~Grid();
  std::unique_ptr<GridImpl> impl;
};

// Rust's progress reporter (src/progress.rs); defined by the bridge.
struct Progress;

std::unique_ptr<Grid> mesh_to_level_set(rust::Slice<const float> points,
                                        rust::Slice<const uint32_t> triangles,
                                        double voxel_size, float half_width,
                                        const Progress& progress);
std::unique_ptr<Grid> mesh_to_shell(rust::Slice<const float> points,
                                    rust::Slice<const uint32_t> triangles,
                                    double voxel_size, float half_width,
                                    float shell_radius, const Progress& progress);
std::unique_ptr<Grid> deep_copy(const Grid& grid);
std::unique_ptr<Grid> rebuild(const Grid& grid, float isovalue, float half_width);
void smooth_union(Grid& a, const Grid& b, float radius);
// levelSetRebuild onto a grid of another voxel size (a coarser copy).
std::unique_ptr<Grid> rebuild_at(const Grid& grid, double voxel_size, float half_width);
// A level set at a finer voxel size whose band values are the quadratic
// B-spline of this one's, sealed by signedFloodFill and pruneLevelSet.
std::unique_ptr<Grid> resample_level_set(const Grid& grid, double voxel_size, float half_width);
std::unique_ptr<Grid> spheres_to_level_set(rust::Slice<const float> centres, rust::Slice<const float> radii,
                                           double voxel_size, float half_width);
void offset_level_set(Grid& grid, float amount);
void active_voxels(const Grid& grid, int32_t dilation, rust::Vec<int32_t>& ijk);
void advect(Grid& grid, rust::Slice<const int32_t> ijk, rust::Slice<const float> velocity, double dt);
void renormalise(Grid& grid, int32_t passes, rust::Slice<const int32_t> corners, int32_t cell);
void csg_union(Grid& a, Grid& b);
void csg_difference(Grid& a, Grid& b);
void csg_intersection(Grid& a, Grid& b);
double voxel_size(const Grid& grid);
float half_width(const Grid& grid);
uint64_t active_voxel_count(const Grid& grid);
uint64_t memory_usage(const Grid& grid);
double level_set_volume(const Grid& grid);
double level_set_area(const Grid& grid);
void volume_to_mesh(const Grid& grid, double isovalue, double adaptivity,
                    rust::Vec<float>& points, rust::Vec<uint32_t>& triangles,
                    rust::Vec<uint32_t>& quads);
void write_vdb(const Grid& grid, rust::Str path, rust::Str name);
std::unique_ptr<Grid> read_vdb(rust::Str path);
void sample_world(const Grid& grid, rust::Slice<const float> points, rust::Vec<float>& values);
// Field export for the Rust mesher (src/mesh/field.rs): the leaf count; every
// leaf node's origin, its 512 values (x-major: offset = x*64 + y*8 + z) and
// its value mask's 8 words,
// into slices of that many, copied in parallel; the sign of the tree
// (value < 0) at voxels outside the leaves; and a write-back of 8^3 tiles
// (inactive, replacing what was there), then of voxel values (active or
// not), followed by pruneLevelSet.
size_t leaf_count(const Grid& grid);
void copy_leaves(const Grid& grid, rust::Slice<int32_t> origins, rust::Slice<float> values,
                 rust::Slice<uint64_t> active);
void inside_at(const Grid& grid, rust::Slice<const int32_t> ijk, rust::Vec<uint8_t>& inside);
void set_values(Grid& grid, rust::Slice<const int32_t> tile_origins,
                rust::Slice<const float> tile_values, rust::Slice<const int32_t> ijk,
                rust::Slice<const float> values, rust::Slice<const uint8_t> active);
// A level set built from leaves (the rasteriser's band): an empty grid, its
// leaves added (origin, 512 values, 8 words of active bits each; origins
// distinct), then sealed by signedFloodFill and pruneLevelSet.
std::unique_ptr<Grid> empty_level_set(double voxel_size, float half_width);
void add_leaves(Grid& grid, rust::Slice<const int32_t> origins, rust::Slice<const float> values,
                rust::Slice<const uint64_t> active);
void seal_band(Grid& grid);
rust::String openvdb_version();

}  // namespace futurist
