//! The one cxx bridge: OpenVDB, and Draco's decoder for compressed glTF
//! (`scene::compressed`). Everything that can throw returns `Result`, so a C++
//! exception becomes an `Err`, never `std::terminate`. Callers go through
//! [`super::LevelSet`] and `scene::compressed`, which validate inputs before
//! they reach C++.

use crate::progress::Progress;

#[cxx::bridge(namespace = "futurist")]
pub(crate) mod bridge {
    extern "Rust" {
        /// Reports a fraction of the current part of a stage (OpenVDB's
        /// interrupter calls it, from any thread).
        type Progress;
        fn within(self: &Progress, fraction: f32);
        fn cancelled(self: &Progress) -> bool;
    }

    unsafe extern "C++" {
        include!("futurist/cpp/vdb.h");

        type Grid;

        fn mesh_to_level_set(
            points: &[f32],
            triangles: &[u32],
            voxel_size: f64,
            half_width: f32,
            progress: &Progress,
        ) -> Result<UniquePtr<Grid>>;
        fn mesh_to_shell(
            points: &[f32],
            triangles: &[u32],
            voxel_size: f64,
            half_width: f32,
            shell_radius: f32,
            progress: &Progress,
        ) -> Result<UniquePtr<Grid>>;
        fn deep_copy(grid: &Grid) -> Result<UniquePtr<Grid>>;
        fn rebuild(grid: &Grid, isovalue: f32, half_width: f32) -> Result<UniquePtr<Grid>>;
        fn smooth_union(a: Pin<&mut Grid>, b: &Grid, radius: f32) -> Result<()>;
        fn rebuild_at(grid: &Grid, voxel_size: f64, half_width: f32) -> Result<UniquePtr<Grid>>;
        fn resample_level_set(
            grid: &Grid,
            voxel_size: f64,
            half_width: f32,
        ) -> Result<UniquePtr<Grid>>;
        fn spheres_to_level_set(
            centres: &[f32],
            radii: &[f32],
            voxel_size: f64,
            half_width: f32,
        ) -> Result<UniquePtr<Grid>>;
        fn offset_level_set(grid: Pin<&mut Grid>, amount: f32) -> Result<()>;
        fn active_voxels(grid: &Grid, dilation: i32, ijk: &mut Vec<i32>) -> Result<()>;
        fn advect(grid: Pin<&mut Grid>, ijk: &[i32], velocity: &[f32], dt: f64) -> Result<()>;
        fn renormalise(grid: Pin<&mut Grid>, passes: i32, corners: &[i32], cell: i32)
        -> Result<()>;
        fn csg_union(a: Pin<&mut Grid>, b: Pin<&mut Grid>) -> Result<()>;
        fn csg_difference(a: Pin<&mut Grid>, b: Pin<&mut Grid>) -> Result<()>;
        fn csg_intersection(a: Pin<&mut Grid>, b: Pin<&mut Grid>) -> Result<()>;
        fn voxel_size(grid: &Grid) -> f64;
        fn half_width(grid: &Grid) -> f32;
        fn active_voxel_count(grid: &Grid) -> u64;
        fn memory_usage(grid: &Grid) -> u64;
        fn level_set_volume(grid: &Grid) -> Result<f64>;
        fn level_set_area(grid: &Grid) -> Result<f64>;
        fn volume_to_mesh(
            grid: &Grid,
            isovalue: f64,
            adaptivity: f64,
            points: &mut Vec<f32>,
            triangles: &mut Vec<u32>,
            quads: &mut Vec<u32>,
        ) -> Result<()>;
        fn write_vdb(grid: &Grid, path: &str, name: &str) -> Result<()>;
        fn read_vdb(path: &str) -> Result<UniquePtr<Grid>>;
        fn sample_world(grid: &Grid, points: &[f32], values: &mut Vec<f32>) -> Result<()>;
        fn leaf_count(grid: &Grid) -> usize;
        fn copy_leaves(
            grid: &Grid,
            origins: &mut [i32],
            values: &mut [f32],
            active: &mut [u64],
        ) -> Result<()>;
        fn inside_at(grid: &Grid, ijk: &[i32], inside: &mut Vec<u8>) -> Result<()>;
        fn set_values(
            grid: Pin<&mut Grid>,
            tile_origins: &[i32],
            tile_values: &[f32],
            ijk: &[i32],
            values: &[f32],
            active: &[u8],
        ) -> Result<()>;
        fn empty_level_set(voxel_size: f64, half_width: f32) -> Result<UniquePtr<Grid>>;
        fn add_leaves(
            grid: Pin<&mut Grid>,
            origins: &[i32],
            values: &[f32],
            active: &[u64],
        ) -> Result<()>;
        fn seal_band(grid: Pin<&mut Grid>) -> Result<()>;
        fn openvdb_version() -> String;
    }

    /// One attribute wanted from a Draco stream: its unique id, and the glTF
    /// component type (5120..=5126) and component count to convert it to.
    struct DracoRequest {
        unique_id: u32,
        component_type: u32,
        components: u32,
    }

    /// One decoded attribute: every point's value as the requested type's
    /// little-endian bytes, tightly packed.
    struct DracoAttribute {
        bytes: Vec<u8>,
    }

    /// A decoded Draco mesh: its point count, its triangles (three point
    /// indices each) and the requested attributes in the requests' order.
    struct DracoMesh {
        points: u32,
        faces: Vec<u32>,
        attributes: Vec<DracoAttribute>,
    }

    unsafe extern "C++" {
        include!("futurist/cpp/draco.h");

        /// Decodes a KHR_draco_mesh_compression stream, which must hold
        /// exactly `points` points and `faces` triangles (refused before
        /// anything is copied otherwise).
        fn decode_draco(
            data: &[u8],
            points: u32,
            faces: u32,
            requests: &[DracoRequest],
        ) -> Result<DracoMesh>;
    }
}

// SAFETY: an OpenVDB FloatGrid owns its tree; nothing in it is tied to the
// creating thread, and the shim's functions take `&Grid` only for reading.
unsafe impl Send for bridge::Grid {}
unsafe impl Sync for bridge::Grid {}
