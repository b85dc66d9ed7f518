//! Fillets of any radius (`--blend`): 4, 8 and 15 mm at the default voxel,
//! on the demo's bouncing ball and on CesiumMan x 8, are written, printable,
//! one body, grow in volume with the radius, contain the sharp union (every
//! vertex of its mesh inside the blended solid or within a voxel of it) and
//! stay within the radius of it (every vertex of the blended mesh within the
//! radius and a voxel of its surface); a blend past the
//! sculpture's size is refused in the same words whatever the copy count.

mod common;

use common::{assert_sculpture, data, futurist};
use futurist::progress::Progress;
use futurist::scene::Scene;
use futurist::sculpt::{Detail, Sculpture, Settings, Technique, sculpt};
use futurist::technique::temporal::{self, Steps};

/// The demo's bouncing ball (`futurist demo`, `synth::bouncing_ball`).
fn bouncing_ball() -> Scene {
    futurist::scene::load_slice(&futurist::synth::bouncing_ball(), None).unwrap()
}

fn copies(scene: &Scene, n: usize, detail: Option<u32>, blend: f32) -> Sculpture {
    let d = Settings::default();
    let s = Settings {
        technique: Technique::Temporal(temporal::Settings {
            steps: Steps::Count(n),
            ..Default::default()
        }),
        detail: detail.map_or(d.detail, Detail::Resolution),
        blend,
        ..d
    };
    sculpt(scene, &s, &Progress::new()).unwrap()
}

/// Voxel (mm) of [`DistanceField`].
const FIELD_VOXEL: f64 = 0.5;

/// The sharp union's signed distance out to `reach` mm, rasterised from its
/// mesh by OpenVDB on a 0.5 mm grid: at each grid point the distance to the
/// nearest triangle found, never less than the true one.
struct DistanceField(futurist::vdb::LevelSet);

impl DistanceField {
    fn of(mesh: &futurist::mesh::TriMesh, reach: f32) -> Self {
        let points: Vec<f32> = mesh.positions.iter().flatten().copied().collect();
        let triangles: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
        let hw = (f64::from(reach) / FIELD_VOXEL).ceil() as f32 + 3.0;
        let ls = futurist::vdb::LevelSet::from_mesh(
            &points,
            &triangles,
            FIELD_VOXEL,
            hw,
            &Progress::new(),
        )
        .unwrap();
        Self(ls)
    }

    /// The largest distance from a vertex of `mesh` to the sharp union, from
    /// above: at each vertex, the distance at the nearest grid point plus
    /// the way there (distances are 1-Lipschitz).
    fn farthest(&self, mesh: &futurist::mesh::TriMesh) -> f32 {
        let v = FIELD_VOXEL as f32;
        let grid: Vec<[f32; 3]> = mesh
            .positions
            .iter()
            .map(|p| p.map(|c| (c / v).round() * v))
            .collect();
        let at = self.0.sample(&grid).unwrap();
        mesh.positions
            .iter()
            .zip(&grid)
            .zip(at)
            .map(|((p, q), d)| d + glam::Vec3::from(*p).distance(glam::Vec3::from(*q)))
            .fold(f32::MIN, f32::max)
    }
}

/// Written, printable, one body; containing `sharp` and within `radius` of
/// it (and a voxel); returns the volume.
fn check_fillet(
    s: &Sculpture,
    sharp: &Sculpture,
    field: &DistanceField,
    radius: f32,
    what: &str,
) -> f64 {
    let shells = assert_sculpture(s, what);
    assert_eq!(shells.bodies.len(), 1, "{what}: {:?}", shells.bodies);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("blended.stl");
    s.write(&out).unwrap();
    assert!(std::fs::metadata(&out).unwrap().len() > 84, "{what}");
    let voxel = s.report.voxel_mm as f32;
    let inside = s.level_set.sample(&sharp.mesh.positions).unwrap();
    let worst = inside.iter().copied().fold(f32::MIN, f32::max);
    assert!(
        worst <= voxel,
        "{what}: a vertex of the sharp union is {worst} mm outside the blended solid"
    );
    let far = field.farthest(&s.mesh);
    assert!(
        far <= radius + voxel,
        "{what}: a vertex of the blended mesh is up to {far} mm from the sharp union, past \
         {radius} mm"
    );
    s.report.mesh.volume
}

fn fillets_grow_and_hold(scene: &Scene, n: usize, detail: Option<u32>, what: &str) {
    let sharp = copies(scene, n, detail, 0.0);
    assert_sculpture(&sharp, what);
    let mut volumes = vec![sharp.report.mesh.volume];
    let voxel = sharp.report.voxel_mm as f32;
    let field = DistanceField::of(&sharp.mesh, 15.0 + voxel);
    for radius in [4.0f32, 8.0, 15.0] {
        let s = copies(scene, n, detail, radius);
        let what = format!("{what} --blend {radius}");
        volumes.push(check_fillet(&s, &sharp, &field, radius, &what));
    }
    assert!(
        volumes.windows(2).all(|w| w[0] < w[1]),
        "{what}: volumes {volumes:?} do not grow with the radius"
    );
}

/// At the default voxel (0.25 mm) every one of these radii is past the
/// band's 8 voxels: each is computed on a coarser grid.
#[test]
fn fillets_of_4_8_and_15_mm_on_the_bouncing_ball() {
    fillets_grow_and_hold(&bouncing_ball(), 24, None, "bouncing ball x 24");
}

/// At 0.5 mm (`--resolution 200`: the default voxel's run is three times
/// as long), 4 mm is the band's 8 voxels and is computed at the
/// sculpture's voxel, 8 and 15 mm on coarser grids.
#[test]
fn fillets_of_4_8_and_15_mm_on_cesium_man_x_8() {
    let scene = futurist::scene::load_path(&data("CesiumMan/CesiumMan.glb")).unwrap();
    fillets_grow_and_hold(&scene, 8, Some(200), "CesiumMan x 8");
}

/// A blend past the sculpture's size is the one impossible request, and its
/// refusal does not move with the copy count; one up to it is not refused.
#[test]
fn a_blend_past_the_size_is_refused_alike_for_any_copy_count() {
    let input = data("CesiumMan/CesiumMan.glb").display().to_string();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.stl").display().to_string();
    let refusal = |count: &str| {
        let o = futurist(&[
            "sculpt", &input, "-o", &out, "--count", count, "--blend", "150",
        ]);
        assert!(!o.status.success(), "{count} copies");
        String::from_utf8_lossy(&o.stderr).trim().to_string()
    };
    let (two, eight) = (refusal("2"), refusal("8"));
    assert_eq!(two, eight);
    assert_eq!(two.lines().count(), 1, "{two}");
    assert!(
        two.contains("--blend") && two.contains("--size 100 mm"),
        "{two}"
    );
    assert!(!std::path::Path::new(&out).exists());
    for n in [2, 8] {
        let s = Settings {
            technique: Technique::Temporal(temporal::Settings {
                steps: Steps::Count(n),
                ..Default::default()
            }),
            blend: 100.0,
            ..Settings::default()
        };
        s.validate().unwrap();
    }
}
