//! What a sculpture's report says: settings, parts, stamps, the technique's
//! own facts, the finishing, the checked mesh, timings and warnings.

use crate::finish::{BaseReport, BridgeReport, Cleaning, Finished, Thickening};
use crate::frame::Frame;
use crate::mesh::check::MeshReport;
use crate::print::PrintReport;
use crate::progress::Timings;
use crate::scene::{Repair, Scene};
use crate::technique::elastic::ElasticReport;
use crate::technique::exploded::ExplodedReport;
use crate::technique::spatial::PathReport;
use crate::technique::sweep::SweepReport;
use crate::technique::{Input, Plan, StampReport, TimeRange};

use super::Settings;

/// One part as reported.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PartReport {
    /// Name.
    pub name: String,
    /// Surface triangles.
    pub triangles: usize,
    /// Skinned.
    pub skinned: bool,
    /// Morph targets.
    pub morph_targets: usize,
    /// How it was made solid: "closed", "filled" or "shell".
    pub solid: &'static str,
    /// Welding and hole filling.
    pub repair: Repair,
}

/// Everything about one sculpture, for `--report`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Report {
    /// futurist version.
    pub futurist: String,
    /// OpenVDB version.
    pub openvdb: String,
    /// Clip index and name, if the scene has clips.
    pub clip: Option<(usize, String)>,
    /// Time range used.
    pub time_range: TimeRange,
    /// The settings as given.
    pub settings: Settings,
    /// Voxel edge used (mm).
    pub voxel_mm: f64,
    /// World -> print frame.
    pub frame: Frame,
    /// Estimated narrow-band voxels before rasterising.
    pub estimated_voxels: u64,
    /// Active voxels of the final level set.
    pub active_voxels: u64,
    /// Parts.
    pub parts: Vec<PartReport>,
    /// Every stamp.
    pub stamps: Vec<StampReport>,
    /// Copies per part.
    pub copies_per_part: Vec<usize>,
    /// Spatial snapshots: each part's path length, spacing and copies.
    pub paths: Vec<PathReport>,
    /// Exploded snapshots: pieces, stamps and seed.
    pub exploded: Option<ExplodedReport>,
    /// The sweep: samples, intervals, the fastest point.
    pub sweep: Option<SweepReport>,
    /// Motion elasticity: lag and advection.
    pub elastic: Option<ElasticReport>,
    /// Bridging, if asked for.
    pub bridge: Option<BridgeReport>,
    /// The base, if asked for.
    pub base: Option<BaseReport>,
    /// Thin walls thickened.
    pub thickening: Option<Thickening>,
    /// Dust removed and cavities filled before meshing.
    pub cleaning: Cleaning,
    /// The reduction of the full mesh, when what is written is reduced.
    pub reduction: Option<crate::finish::Reduction>,
    /// Walls, crossings and bed.
    pub print: PrintReport,
    /// The checked mesh.
    pub mesh: MeshReport,
    /// Time as colour, if asked for: the palette's range, the bands.
    pub colour: Option<crate::colour::ColourReport>,
    /// Stage timings (s).
    pub timings: Timings,
    /// Warnings from loading and sculpting.
    pub warnings: Vec<String>,
}

/// What the orchestrator knows beyond the plan and the finished solid.
pub struct Facts<'a> {
    /// What the technique planned from.
    pub input: &'a Input<'a>,
    /// The settings.
    pub settings: &'a Settings,
    /// Estimated narrow-band voxels.
    pub estimated_voxels: u64,
    /// Motion elasticity's report.
    pub elastic: Option<ElasticReport>,
    /// Stage timings.
    pub timings: Timings,
}

impl Report {
    /// The joining finishing did, in one line (the summary's): how many
    /// bodies were joined and with what ("joined 308 bodies into one with 12
    /// motion tubes and 296 straight tubes"), or, with bridging off, how
    /// many bodies were kept apart; `None` for a solid that was one body.
    pub fn joining(&self) -> Option<String> {
        let Some(b) = &self.bridge else {
            return (self.mesh.bodies > 1).then(|| {
                format!(
                    "{} separate bodies kept apart (`pieces`): not one piece",
                    self.mesh.bodies
                )
            });
        };
        if b.bodies_before < 2 {
            return None;
        }
        let mut with = Vec::new();
        for (n, what) in [
            (b.path_tubes, "motion tube"),
            (b.gap_tubes, "straight tube"),
        ] {
            if n > 0 {
                with.push(format!("{n} {what}{}", if n == 1 { "" } else { "s" }));
            }
        }
        if let Some(base) = self.base.as_ref().filter(|_| b.on_base) {
            with.push(match base.struts {
                0 => "a base where tubes could not reach".to_string(),
                n => format!(
                    "a base with {n} strut{} where tubes could not reach",
                    if n == 1 { "" } else { "s" }
                ),
            });
        }
        let into = match b.bodies_after {
            1 => "one".to_string(),
            n => n.to_string(),
        };
        let last = with.pop().unwrap_or_default();
        let with = if with.is_empty() {
            last
        } else {
            format!("{} and {last}", with.join(", "))
        };
        Some(format!(
            "joined {} bodies into {into} with {with}",
            b.bodies_before
        ))
    }
}

/// The report of a sculpture: warnings in the order loading, technique,
/// finishing and parts gave them.
pub fn assemble(
    facts: Facts,
    plan: Plan,
    finished: &Finished,
    coloured: &crate::colour::Coloured,
) -> Report {
    let (input, s) = (facts.input, facts.settings);
    let scene = input.scene;
    let mut warnings = scene.warnings.clone();
    if input.clip.is_none() {
        warnings.push("the file has no animation: sculpting the rest pose".into());
    }
    warnings.extend(plan.warnings);
    warnings.extend(scene.nearest_frames(plan.stamps.iter().map(|st| st.time)));
    warnings.extend(finishing_warnings(finished, s.print.min_wall));
    let (parts, part_warnings) = parts(scene, input.shell_part, s.shell);
    warnings.extend(part_warnings);
    Report {
        futurist: env!("CARGO_PKG_VERSION").to_string(),
        openvdb: crate::vdb::openvdb_version(),
        clip: input.clip.map(|c| (c, scene.clips[c].name.clone())),
        time_range: input.range,
        settings: s.clone(),
        voxel_mm: input.voxel,
        frame: plan.frame,
        estimated_voxels: facts.estimated_voxels,
        active_voxels: finished.level_set.active_voxel_count(),
        parts,
        copies_per_part: plan
            .stamps
            .iter()
            .fold(vec![0; scene.parts.len()], |mut n, st| {
                n[st.part] += 1;
                n
            }),
        stamps: plan.stamp_reports,
        paths: plan.paths,
        elastic: facts.elastic,
        exploded: plan.exploded,
        sweep: plan.sweep,
        bridge: finished.bridge.clone(),
        base: finished.base.clone(),
        thickening: finished.thickening,
        cleaning: finished.cleaning.clone(),
        reduction: finished.reduction.clone(),
        mesh: finished.print.mesh.clone(),
        print: finished.print.clone(),
        colour: crate::colour::ColourReport::of(coloured, s.colour, &s.palette, input.range),
        timings: facts.timings,
        warnings,
    }
}

/// Every part as reported, with a warning for each one that was open.
fn parts(scene: &Scene, shell_part: &[bool], shell_mm: f32) -> (Vec<PartReport>, Vec<String>) {
    let mut warnings = Vec::new();
    let parts = scene
        .parts
        .iter()
        .zip(shell_part)
        .map(|(p, &shell)| {
            let m = &scene.meshes[p.mesh];
            let r = &m.repair;
            let solid = if shell {
                warnings.push(format!(
                    "part '{}' is open ({} open edges after filling {} holes): made a {shell_mm} mm shell",
                    p.name, r.open_edges, r.holes_filled
                ));
                "shell"
            } else if r.was_closed() {
                "closed"
            } else {
                warnings.push(format!(
                    "part '{}' was open: {} holes filled ({} boundary edges)",
                    p.name, r.holes_filled, r.boundary_edges
                ));
                "filled"
            };
            PartReport {
                name: p.name.clone(),
                triangles: m.triangles.len(),
                skinned: p.skin.is_some(),
                morph_targets: m.targets.len(),
                solid,
                repair: r.clone(),
            }
        })
        .collect();
    (parts, warnings)
}

/// Warnings about what finishing did and what the check found (the first
/// mesh failure is the error itself, not repeated here).
fn finishing_warnings(f: &Finished, min_wall: f32) -> Vec<String> {
    let mut warnings = f.warnings.clone();
    if let Some(b) = &f.bridge
        && b.bodies_after > 1
    {
        warnings.push(format!(
            "bridging left {} bodies (from {}): raise `bridge_radius`",
            b.bodies_after, b.bodies_before
        ));
    }
    let c = &f.cleaning;
    if c.dust_removed > 0 {
        warnings.push(format!(
            "removed {} loose speck(s) too small to print (under {:.2} mm³; {:.3} mm³ in all)",
            c.dust_removed, c.floor_mm3, c.dust_volume_mm3
        ));
    }
    if c.cavities_filled > 0 {
        warnings.push(format!(
            "filled {} sealed cavit{} ({:.1} mm³ in all)",
            c.cavities_filled,
            if c.cavities_filled == 1 { "y" } else { "ies" },
            c.cavities_filled_mm3
        ));
    }
    if let Some(t) = &f.thickening {
        warnings.push(format!(
            "walls thinner than `min_wall` {min_wall} mm (down to {:.2} mm) were thickened in {} round(s)",
            t.thinnest_before.unwrap_or(0.0),
            t.rounds
        ));
    }
    let skip = usize::from(f.print.mesh.failure().is_some());
    warnings.extend(f.print.problems.iter().skip(skip).cloned());
    warnings
}
