//! `rememnav scenes …`: generate, inspect and export scenes.

use std::fmt::Write as _;
use std::io::Write as _;

use anyhow::Context;
use rememnav_sim::{
    HouseConfig, NavGrid, NavGridConfig, Scene, format, generate_house, load_scene, save_scene,
    write_ply,
};

use crate::cli::{ExportMeshArgs, ExportNavgridArgs, GenerateArgs, InfoArgs};

pub(crate) fn generate(args: &GenerateArgs) -> anyhow::Result<()> {
    let config = HouseConfig { seed: args.seed, rooms: args.rooms, voxel_size_m: args.voxel_size };
    let scene = generate_house(&config).context("generating the house")?;
    save_scene(&scene, &args.out)?;
    tracing::info!(
        "wrote {} ({} rooms, {} objects, {} voxels) to {}",
        scene.meta().name,
        scene.rooms().len(),
        scene.objects().len(),
        scene.grid().occupied_count(),
        args.out.display()
    );
    Ok(())
}

/// The room and object tables of a scene as text.
pub(crate) fn describe(scene: &Scene) -> String {
    let mut out = String::new();
    let grid = scene.grid();
    let b = grid.bounds();
    let meta = scene.meta();
    let _ = writeln!(out, "scene      {}", meta.name);
    let _ = writeln!(out, "generator  {}", meta.generator);
    if let Some(seed) = meta.seed {
        let _ = writeln!(out, "seed       {seed}");
    }
    let [nx, ny, nz] = grid.dims();
    let _ = writeln!(
        out,
        "grid       {nx}×{ny}×{nz} voxels of {:.3} m, x [{:.2}, {:.2}) y [{:.2}, {:.2}) z [{:.2}, {:.2}) m, {} occupied",
        grid.voxel_size_m(),
        b.min.x,
        b.max.x,
        b.min.y,
        b.max.y,
        b.min.z,
        b.max.z,
        grid.occupied_count()
    );
    let _ = writeln!(out, "\nrooms ({})", scene.rooms().len());
    for r in scene.rooms() {
        let [sx, sy, _] = r.aabb.size();
        let _ = writeln!(
            out,
            "  {:>3}  {:<12} x [{:6.2}, {:6.2})  y [{:6.2}, {:6.2})  {:5.1} m²",
            r.id.0,
            r.room_type.as_str(),
            r.aabb.min.x,
            r.aabb.max.x,
            r.aabb.min.y,
            r.aabb.max.y,
            sx * sy
        );
    }
    let _ = writeln!(out, "\nobjects ({})", scene.objects().len());
    for o in scene.objects() {
        let room = o.room.map_or_else(|| "-".to_owned(), |r| r.0.to_string());
        let c = o.aabb.center();
        let _ = writeln!(
            out,
            "  {:>4}  {:<16} room {:>3}  centre ({:6.2}, {:6.2}, {:5.2})  {:>7} voxels",
            o.id.0,
            o.category.as_str(),
            room,
            c.x,
            c.y,
            c.z,
            o.voxel_count
        );
    }
    out
}

pub(crate) fn info(args: &InfoArgs) -> anyhow::Result<()> {
    let scene = load_scene(&args.scene)?;
    std::io::stdout().lock().write_all(describe(&scene).as_bytes()).context("writing to stdout")?;
    Ok(())
}

pub(crate) fn export_mesh(args: &ExportMeshArgs) -> anyhow::Result<()> {
    let scene = load_scene(&args.scene)?;
    let mut bytes = Vec::new();
    let stats = write_ply(&scene, &mut bytes)?;
    format::write_atomically(&args.out, &bytes)?;
    tracing::info!(
        "wrote {} triangles ({} merged quads, {} vertices, {:.1} MB) to {}",
        stats.faces,
        stats.quads,
        stats.vertices,
        stats.bytes as f64 / 1e6,
        args.out.display()
    );
    Ok(())
}

pub(crate) fn export_navgrid(args: &ExportNavgridArgs) -> anyhow::Result<()> {
    let scene = load_scene(&args.scene)?;
    let config = NavGridConfig::default();
    let grid = NavGrid::from_scene(&scene, &config)?;
    let data: Vec<u8> = grid.mask().iter().map(|&b| u8::from(b)).collect();
    let npy = crate::output::npy_bytes("|u1", grid.height(), grid.width(), &data);
    format::write_atomically(&args.out, &npy)?;
    let sidecar = args.out.with_extension("json");
    let meta = serde_json::json!({
        "scene": scene.meta().name,
        "origin_m": grid.origin_xy(),
        "cell_size_m": grid.cell_size_m(),
        "index_order": "yx",
        "shape": [grid.height(), grid.width()],
        "values": {"1": "navigable", "0": "not navigable"},
        "agent_radius_m": config.agent_radius_m,
        "agent_height_m": config.agent_height_m,
        "max_step_m": config.max_step_m,
        "navigable_cells": grid.navigable_count(),
        "components": grid.component_sizes().len(),
    });
    let text = serde_json::to_string_pretty(&meta).context("encoding the grid sidecar")?;
    format::write_atomically(&sidecar, text.as_bytes())?;
    tracing::info!(
        "wrote a {}×{} grid ({} navigable cells, {} components) to {} and {}",
        grid.width(),
        grid.height(),
        grid.navigable_count(),
        grid.component_sizes().len(),
        args.out.display(),
        sidecar.display()
    );
    Ok(())
}
