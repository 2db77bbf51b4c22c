//! The seeded procedural house generator: [`generate_house`] turns a [`HouseConfig`] (seed,
//! room count, voxel size) into a furnished single-floor [`Scene`](crate::Scene).
//!
//! # Algorithm
//!
//! 1. **Program.** The rooms: always a living room, a bedroom and a bathroom; a kitchen from
//!    four rooms on; a hallway from six (and half the time at five); then dining room, office,
//!    more bedrooms (up to four) and a second bathroom, drawn by the seed. Room ids follow the
//!    type: living room (`RoomId(0)`), hallway, kitchen, dining room, bedrooms, bathrooms, office.
//! 2. **Layout** (`layout.rs`). Rooms are rectangles around a hub (the hallway, or the living
//!    room when there is none): two rows along the hub's long sides, one room closing its east
//!    end, and with a hallway the living room at its west end. Interior sizes are drawn from
//!    per-type ranges — bedroom 3.0–4.5 × 3.5–5.0 m, bathroom 1.8–3.0 × 2.2–3.5 m, kitchen
//!    2.6–4.0 × 3.0–5.0 m, living room 4–6 × 5–7 m (the largest), dining room 3.0–4.2 × 3.4–5.0 m,
//!    office 2.6–3.6 × 3.0–4.2 m, hallway 1.2–1.8 m wide — shrunk towards their minimum if the
//!    house would exceed 30 m × 30 m; no room is larger than the living room. Every room gets a
//!    doorway (0.9–1.0 m wide, 2.1 m high) to the hub or to a row neighbour that has one, a
//!    spanning tree of the adjacency graph, so every room is reachable; extra doorways join
//!    plausible neighbours (kitchen–dining room, living–dining room, bedroom–bathroom as an
//!    en-suite), at most two doorways for bathrooms and narrow rooms. Windows go in exterior
//!    walls.
//! 3. **Shell** (`structure.rs`). Floor slab (the voxel layer below `z = 0`) and ceiling slab
//!    (the layer above the 2.5–2.8 m ceiling height), one instance each per room (wood in living
//!    rooms, bedrooms, offices and dining rooms, tile in bathrooms and kitchens); walls 0.10 m
//!    thick at 5 cm voxels (two voxels, one on each room's side, painted per room), one instance
//!    per pair of regions: walls between rooms have `room: None`, exterior walls the room they
//!    enclose; doorways cut to the door height with a one-voxel frame ([`Category::Door`],
//!    `room: None`) that does not narrow the opening; windows as glass in the wall (the house
//!    stays closed).
//! 4. **Furniture** (`room.rs`, `living.rs`, `service.rs`,
//!    `models.rs`, `fixtures.rs`, `decor.rs`, `placer.rs`). Each room is furnished by rules of
//!    its type, most important piece first: bed and nightstands in bedrooms, toilet, vanity and
//!    bathtub or shower in bathrooms, a tv facing a sofa across a coffee table in living rooms,
//!    a counter run with sink, stove and fridge in kitchens, a table with chairs all round in
//!    dining rooms, a desk with monitor and chair in offices; plants, shelves, cabinets, lamps,
//!    rugs and pictures around them. Every furniture object has `room: Some(the room it stands
//!    in)`.
//!
//! # Guarantees
//!
//! * **Doorways stay clear.** No furniture stands within 1.1 m of a doorway, over the door
//!   width plus 0.2 m either side, on either side of the wall.
//! * **Rooms stay walkable.** Every placement is checked with a flood fill of the free floor for
//!   an agent of radius 0.18 m. A column is blocked by a voxel whose centre is in
//!   `z ∈ (0.05, 0.9]` m (the agent is 0.88 m tall), and a cell is free when no blocked column's
//!   footprint square is within the radius of its centre, as [`NavGrid`](crate::NavGrid)
//!   measures it. From each doorway of a room the agent reaches every other doorway, a free spot
//!   within 0.85 m of every goal object (`chair`, `bed`, `plant`, `toilet`, `tv_monitor`,
//!   `sofa`), and all but 0.3 m² of the room's free floor. A 0.3 m deep zone in front of sofas,
//!   tvs, armchairs, toilets and floor plants is kept free, so they are not walled in or hidden.
//!   The tests check the finished scenes on their voxels (goals within 1.0 m), and with the
//!   navigation grid and ObjectNav view points.
//! * **Rugs** are one voxel thick and lie on the floor, under furniture. They are not obstacles
//!   (their voxels sit below the 0.05 m band), so navigation must treat a one-voxel step as
//!   walkable, as [`NavGridConfig::max_step_m`](crate::NavGridConfig::max_step_m) = 0.05 m does.
//!   At voxel sizes over 5 cm there are no rugs.
//! * **Nothing floats.** Furniture stands on the floor or on other furniture; pictures, towels,
//!   wall cabinets and range hoods hang on walls where there is no doorway or window; pendant
//!   lamps hang from the ceiling.
//! * **Determinism.** The same configuration gives the same scene, bit for bit: a hand-written
//!   RNG (`SplitMix64`, one stream per stage and per room), no clocks, no hash-map iteration. A
//!   deliberate change of output bumps [`GENERATOR_VERSION`] and updates the pinned fingerprints
//!   in this module's tests.
//!
//! [`Category::Door`]: crate::Category::Door

mod config;
mod decor;
mod fixtures;
mod frame;
mod generate;
mod layout;
mod living;
mod models;
mod paint;
mod palette;
mod placer;
mod room;
mod service;
mod structure;
#[cfg(test)]
mod tests;

pub use config::{
    GENERATOR_VERSION, HouseConfig, MAX_ROOMS, MAX_VOXEL_SIZE_M, MIN_ROOMS, MIN_VOXEL_SIZE_M,
};
pub use generate::generate_house;
