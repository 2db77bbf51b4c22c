//! Furnishing kitchens, dining rooms and bathrooms: rooms built around fixtures and tables (the
//! rules are listed in [`room`](crate::house::room)).

use crate::house::decor;
use crate::house::fixtures::{self, Module};
use crate::house::frame::{Dir, Frame, Rect, Side};
use crate::house::models::{self, Spot};
use crate::house::palette::{self as pal, choose};
use crate::house::room::{Pref, Room, blocking};

pub(crate) fn bathroom(r: &mut Room<'_>) {
    // The toilet's footprint keeps 0.1 m free either side when it can.
    for width in [0.6, 0.5, 0.4] {
        if let Some((spot, _, _)) = r.against_wall(width, 0.7, 0.85, true, Pref::Any) {
            fixtures::toilet(&mut r.p, &spot, &mut r.rng);
            break;
        }
    }
    if !(r.rng.chance(0.8) && bathtub(r)) {
        shower(r);
    }
    let vw = r.rng.uniform(0.6, 0.9);
    for width in [vw, 0.5] {
        if let Some((spot, _, _)) = r.against_wall(width, 0.5, 1.1, false, Pref::Any) {
            fixtures::vanity(&mut r.p, &spot, &mut r.rng);
            break;
        }
    }
    for _ in 0..r.rng.range_i32(1, 2) {
        let w = r.rng.uniform(0.4, 0.5);
        let z0 = r.rng.uniform(0.95, 1.1);
        if let Some((spot, _, _)) = r.hang(w, (z0, z0 + 0.6), None) {
            fixtures::towel(&mut r.p, &spot, &mut r.rng, z0, z0 + 0.6);
        }
    }
    if r.rng.chance(0.3) {
        let h = r.rng.uniform(1.6, 1.9);
        let w = r.rng.uniform(0.4, 0.6);
        r.cabinet(w, 0.35, h);
    }
    if r.rng.chance(0.2) {
        r.floor_plant(0.35);
    }
}

fn bathtub(r: &mut Room<'_>) -> bool {
    let interior = r.interior();
    let d = r.cr(0.7, 0.75);
    let mut cands = Vec::new();
    for side in Side::ALL {
        let len = r.pl.walls.length(side);
        // Wall to wall when the room is just a bathtub wide.
        let w = if len >= r.c(1.5) && len <= r.c(1.8) { len } else { r.cr(1.5, 1.7) };
        if w > len {
            continue;
        }
        let jitter = r.rng.uniform(0.0, 0.3);
        cands.push((1.0 + jitter, (side, 0, w)));
        cands.push((1.0 + jitter - 0.1, (side, len - w, w)));
    }
    let found = r.search(cands, |&(side, u, w)| {
        vec![blocking(Frame::on_side(&interior, side, u, 0).rect(w, d), 0.75, false)]
    });
    let Some((side, u, w)) = found else { return false };
    let rect = Frame::on_side(&interior, side, u, 0).rect(w, d);
    let spot = r.spot(&rect, side.inward());
    fixtures::bathtub(&mut r.p, &spot);
    if r.rng.chance(0.5) {
        let mw = r.c(0.8);
        r.rug(Frame::on_side(&interior, side, u + w / 2 - mw / 2, d + 1).rect(mw, r.c(0.5)));
    }
    true
}

fn shower(r: &mut Room<'_>) -> bool {
    let interior = r.interior();
    for size in [0.9, 0.8] {
        let w = r.c(size);
        let mut cands = Vec::new();
        for side in Side::ALL {
            let len = r.pl.walls.length(side);
            if w > len {
                continue;
            }
            cands.push((r.rng.unit(), (side, 0)));
            cands.push((r.rng.unit(), (side, len - w)));
        }
        let found = r.search(cands, |&(side, u)| {
            vec![blocking(Frame::on_side(&interior, side, u, 0).rect(w, w), 2.0, false)]
        });
        if let Some((side, u)) = found {
            let spot = r.spot(&Frame::on_side(&interior, side, u, 0).rect(w, w), side.inward());
            fixtures::shower(&mut r.p, &spot, u == 0);
            return true;
        }
    }
    false
}

/// Splits `len` cells of counter into modules `(kind, u0, u1)` (cells): a sink and a stove when
/// they fit, base cabinets of at most 0.6 m in between.
fn counter_modules(r: &mut Room<'_>, len: i32, sink: bool, stove: bool) -> Vec<(Module, i32, i32)> {
    let mut special = Vec::new();
    let (sw, tw) = (r.c(0.8), r.c(0.6));
    let mut rest = len;
    if sink && rest >= sw + r.c(0.3) {
        special.push((Module::Sink, sw));
        rest -= sw;
    }
    if stove && rest >= tw + r.c(0.3) {
        special.push((Module::Stove, tw));
        rest -= tw;
    }
    r.rng.shuffle(&mut special);
    // Base cabinet lengths before, between and after the special modules.
    let slots = special.len() + 1;
    let mut parts = vec![0; slots];
    let unit = r.c(0.3);
    let mut left = rest;
    while left >= unit {
        let i = r.rng.below(slots as u64) as usize;
        parts[i] += unit;
        left -= unit;
    }
    parts[slots - 1] += left;
    let mut out = Vec::new();
    let mut u = 0;
    let max_base = r.c(0.6);
    for (i, &part) in parts.iter().enumerate() {
        let mut p = part;
        while p > 0 {
            let w = if p > max_base + unit / 2 { max_base } else { p };
            out.push((Module::Base, u, u + w));
            u += w;
            p -= w;
        }
        if let Some(&(kind, w)) = special.get(i) {
            out.push((kind, u, u + w));
            u += w;
        }
    }
    out
}

/// Where a counter run went.
#[derive(Debug, Clone, Copy)]
struct Run {
    side: Side,
    u: i32,
    len: i32,
}

pub(crate) fn kitchen(r: &mut Room<'_>) {
    let style = fixtures::KitchenStyle::new(&mut r.rng);
    let interior = r.interior();
    let d = r.c(0.6);
    let fw = r.c(0.7);
    let want = r.cr(1.8, 3.6);
    let fridge_h = r.rng.uniform(1.75, 1.95).min(r.ceiling - 0.3);
    let mut cands = Vec::new();
    for side in Side::ALL {
        let len = r.pl.walls.length(side);
        for fridge in [0, 1, 2] {
            let f = if fridge == 0 { 0 } else { fw };
            let run = want.min(len - f);
            if run < r.c(1.2) {
                continue;
            }
            let score = f64::from(run) / f64::from(want)
                + if fridge > 0 { 0.5 } else { 0.0 }
                + r.rng.uniform(0.0, 0.3);
            let door = if r.pl.has_door(side) { 0.2 } else { 0.0 };
            cands.push((score - door, (side, 0, run, fridge)));
            cands.push((score - door - 0.05, (side, len - run - f, run, fridge)));
        }
    }
    // fridge: 0 none, 1 before the run (at u), 2 after it.
    let pieces = |&(side, u, run, fridge): &(Side, i32, i32, i32)| {
        let at = |u: i32, w: i32, h: i32| Frame::on_side(&interior, side, u, 0).rect(w, h);
        match fridge {
            1 => vec![
                blocking(at(u, fw, d), fridge_h, false),
                blocking(at(u + fw, run, d), 1.1, false),
            ],
            2 => vec![
                blocking(at(u, run, d), 1.1, false),
                blocking(at(u + run, fw, d), fridge_h, false),
            ],
            _ => vec![blocking(at(u, run, d), 1.1, false)],
        }
    };
    let mut first = None;
    if let Some((side, u, run, fridge)) = r.search(cands, pieces) {
        let start = if fridge == 1 { u + fw } else { u };
        if fridge > 0 {
            let fu = if fridge == 1 { u } else { u + run };
            let spot = r.spot(&Frame::on_side(&interior, side, fu, 0).rect(fw, d), side.inward());
            fixtures::refrigerator(&mut r.p, &spot, &mut r.rng, fridge_h);
        }
        let modules = counter_modules(r, run, true, true);
        draw_run(r, &style, Run { side, u: start, len: run }, &modules);
        first = Some(Run { side, u: start, len: run });
    }
    if let Some(run) = first
        && r.rng.chance(0.6)
    {
        second_run(r, &style, run, d);
    }
    let area = f64::from(interior.width() * interior.height()) * r.s() * r.s();
    if area > 14.0 && r.rng.chance(0.35) {
        island_group(r, &style);
    } else if r.rng.chance(0.6) {
        let (tw, td) = (r.rng.uniform(0.8, 1.2), r.rng.uniform(0.7, 0.8));
        table_group(r, (tw, td), 2, false);
    }
    if r.rng.chance(0.3) {
        r.floor_plant(0.45);
    }
    if r.rng.chance(0.3) {
        r.picture(None);
    }
}

fn draw_run(
    r: &mut Room<'_>,
    style: &fixtures::KitchenStyle,
    run: Run,
    modules: &[(Module, i32, i32)],
) {
    let interior = r.interior();
    let s = r.s();
    let d = r.c(0.6);
    let f = Frame::on_side(&interior, run.side, run.u, 0);
    let spot = Spot::new(f, run.len, d, s);
    let metres: Vec<(Module, f64, f64)> =
        modules.iter().map(|&(k, a, b)| (k, f64::from(a) * s, f64::from(b) * s)).collect();
    fixtures::counter_run(&mut r.p, &spot, &metres, style);
    let top = (r.ceiling - 0.3).min(2.2);
    for &(kind, a, b) in modules {
        let (ua, ub) = (run.u + a, run.u + b);
        let (fa, fb) = (f64::from(a) * s, f64::from(b) * s);
        match kind {
            Module::Stove => {
                if r.pl.try_hang(run.side, ua, ub, 1.5, r.ceiling) {
                    let ceiling = r.ceiling;
                    fixtures::range_hood(&mut r.p, &spot, (fa, fb), 1.5, ceiling);
                }
            }
            Module::Base | Module::Sink => {
                if r.pl.try_hang(run.side, ua, ub, 1.45, top) {
                    fixtures::wall_cabinet(&mut r.p, &spot, (fa, fb), (1.45, top), style);
                } else if kind == Module::Base && r.rng.chance(0.3) {
                    r.small_plant_on(&spot, (f64::midpoint(fa, fb), 0.15), 0.9);
                }
            }
        }
    }
}

/// A second counter run round a corner of the first.
fn second_run(r: &mut Room<'_>, style: &fixtures::KitchenStyle, first: Run, d: i32) {
    let interior = r.interior();
    let (start_side, end_side) = first.side.neighbours();
    let len_first = r.pl.walls.length(first.side);
    let mut cands = Vec::new();
    let want = r.cr(1.2, 2.4);
    for (side, at_start) in [(start_side, true), (end_side, false)] {
        let len = r.pl.walls.length(side);
        // The corner shared with the first run's wall: the neighbour's end for the start side.
        let touches = if at_start { first.u == 0 } else { first.u + first.len == len_first };
        let run = want.min(len - if touches { d } else { 0 });
        if run < r.c(0.9) {
            continue;
        }
        // Leave the corner square to the first run when it reaches the corner; otherwise take it.
        let skip = if touches { d } else { 0 };
        let u = if at_start { len - skip - run } else { skip };
        cands.push((if touches { 1.0 } else { 0.5 } + r.rng.uniform(0.0, 0.2), (side, u, run)));
    }
    let found = r.search(cands, |&(side, u, run)| {
        vec![blocking(Frame::on_side(&interior, side, u, 0).rect(run, d), 1.1, false)]
    });
    if let Some((side, u, run)) = found {
        let modules = counter_modules(r, run, false, false);
        draw_run(r, style, Run { side, u, len: run }, &modules);
    }
}

/// A kitchen island with stools along its overhang.
fn island_group(r: &mut Room<'_>, style: &fixtures::KitchenStyle) {
    let interior = r.interior();
    let (iw, id) = (r.cr(1.2, 1.8), r.cr(0.8, 0.9));
    let sw = r.c(0.35);
    let n = ((f64::from(iw) * r.s() / 0.6).floor() as i32).clamp(1, 3);
    let mut cands = Vec::new();
    let step = r.c(0.2);
    for facing in [Dir::PosY, Dir::NegY, Dir::PosX, Dir::NegX] {
        for y in (interior.y0..interior.y1).step_by(step as usize) {
            for x in (interior.x0..interior.x1).step_by(step as usize) {
                let cx = f64::from(interior.x0 + interior.x1) / 2.0;
                let cy = f64::from(interior.y0 + interior.y1) / 2.0;
                let dist = (f64::from(x) - cx).hypot(f64::from(y) - cy)
                    / f64::from(interior.width().max(interior.height()));
                cands.push((-dist + r.rng.uniform(0.0, 0.2), (x, y, facing)));
            }
        }
    }
    let layout = |&(x, y, facing): &(i32, i32, Dir)| {
        let f = Frame { ox: x, oy: y, facing };
        let mut v = vec![(f.rect(iw, id), facing)];
        for i in 0..n {
            let u = iw * (2 * i + 1) / (2 * n) - sw / 2;
            v.push((
                Frame { ox: f.corner(u, id).0, oy: f.corner(u, id).1, facing }.rect(sw, sw),
                facing.opposite(),
            ));
        }
        v
    };
    let found = r
        .search(cands, |c| layout(c).iter().map(|&(rect, _)| blocking(rect, 0.9, false)).collect());
    if let Some(c) = found {
        for (i, (rect, facing)) in layout(&c).into_iter().enumerate() {
            let spot = r.spot(&rect, facing);
            if i == 0 {
                fixtures::island(&mut r.p, &spot, style);
            } else {
                models::stool(&mut r.p, &spot, &mut r.rng, 0.65);
            }
        }
    }
}

/// A table with chairs around it (`per_side` along each long side, maybe one at each end),
/// near the middle of the room; fewer chairs are tried when they do not fit.
fn table_group(r: &mut Room<'_>, size_m: (f64, f64), per_side: i32, ends: bool) -> Option<Rect> {
    let interior = r.interior();
    let (tw, td) = (r.c(size_m.0), r.c(size_m.1));
    let (cw, cd) = (r.c(0.45), r.c(0.45));
    let step = r.c(0.15);
    let long_x = interior.width() >= interior.height();
    let mut configs = vec![(per_side, ends)];
    if ends {
        configs.push((per_side, false));
    }
    for n in (1..per_side).rev() {
        configs.push((n, false));
    }
    let wood = choose(pal::WOODS, &mut r.rng, 8);
    let seat = if r.rng.chance(0.5) { wood } else { choose(pal::UPHOLSTERY, &mut r.rng, 8) };
    for (n, ends) in configs {
        let mut cands = Vec::new();
        for along_x in [long_x, !long_x] {
            let (gw, gh) = if along_x { (tw, td) } else { (td, tw) };
            for y in (interior.y0..=interior.y1 - gh).step_by(step as usize) {
                for x in (interior.x0..=interior.x1 - gw).step_by(step as usize) {
                    let cx = f64::from(x) + f64::from(gw) / 2.0
                        - f64::from(interior.x0 + interior.x1) / 2.0;
                    let cy = f64::from(y) + f64::from(gh) / 2.0
                        - f64::from(interior.y0 + interior.y1) / 2.0;
                    let dist = cx.hypot(cy) / f64::from(interior.width().max(interior.height()));
                    let pref = if along_x == long_x { 0.2 } else { 0.0 };
                    cands.push((pref - dist + r.rng.uniform(0.0, 0.15), (x, y, along_x)));
                }
            }
        }
        let layout = |&(x, y, along_x): &(i32, i32, bool)| {
            table_layout((x, y, along_x), (tw, td), (cw, cd), n, ends)
        };
        let found =
            r.search(cands, |c| {
                layout(c)
                    .iter()
                    .enumerate()
                    .map(|(i, &(rect, _))| {
                        if i == 0 { blocking(rect, 0.8, false) } else { blocking(rect, 0.95, true) }
                    })
                    .collect()
            });
        if let Some(c) = found {
            let pieces = layout(&c);
            let table_rect = pieces[0].0;
            for (i, (rect, facing)) in pieces.into_iter().enumerate() {
                let spot = r.spot(&rect, facing);
                if i == 0 {
                    models::table(&mut r.p, &spot, wood, 0.75);
                } else {
                    models::chair(&mut r.p, &spot, wood, seat);
                }
            }
            return Some(table_rect);
        }
    }
    None
}

/// Table rect and chairs `(rect, facing)` for a table at `(x, y)` with its long side along x
/// (`along_x`) or y.
fn table_layout(
    (x, y, along_x): (i32, i32, bool),
    (tw, td): (i32, i32),
    (cw, cd): (i32, i32),
    n: i32,
    ends: bool,
) -> Vec<(Rect, Dir)> {
    let mut out = Vec::new();
    if along_x {
        let t = Rect::new(x, y, x + tw, y + td);
        out.push((t, Dir::PosY));
        for i in 0..n {
            let cx = x + tw * (2 * i + 1) / (2 * n) - cw / 2;
            out.push((Rect::new(cx, y + td, cx + cw, y + td + cd), Dir::NegY));
            out.push((Rect::new(cx, y - cd, cx + cw, y), Dir::PosY));
        }
        if ends {
            let cy = y + td / 2 - cw / 2;
            out.push((Rect::new(x - cd, cy, x, cy + cw), Dir::PosX));
            out.push((Rect::new(x + tw, cy, x + tw + cd, cy + cw), Dir::NegX));
        }
    } else {
        let t = Rect::new(x, y, x + td, y + tw);
        out.push((t, Dir::PosX));
        for i in 0..n {
            let cy = y + tw * (2 * i + 1) / (2 * n) - cw / 2;
            out.push((Rect::new(x + td, cy, x + td + cd, cy + cw), Dir::NegX));
            out.push((Rect::new(x - cd, cy, x, cy + cw), Dir::PosX));
        }
        if ends {
            let cx = x + td / 2 - cw / 2;
            out.push((Rect::new(cx, y - cd, cx + cw, y), Dir::PosY));
            out.push((Rect::new(cx, y + tw, cx + cw, y + tw + cd), Dir::NegY));
        }
    }
    out
}

pub(crate) fn dining_room(r: &mut Room<'_>) {
    let tw = r.rng.uniform(1.2, 1.8);
    let td = r.rng.uniform(0.8, 1.0);
    let per_side = ((tw / 0.6).floor() as i32).max(1);
    let ends = r.rng.chance(0.6);
    let rug = r.rng.chance(0.4);
    if let Some(table) = table_group(r, (tw, td), per_side, ends) {
        let s = r.s();
        let centre =
            (f64::from(table.x0 + table.x1) * s / 2.0, f64::from(table.y0 + table.y1) * s / 2.0);
        if r.rng.chance(0.7) {
            let z = (r.ceiling - 0.85).max(1.6);
            let ceiling = r.ceiling;
            decor::pendant_lamp(&mut r.p, &mut r.rng, centre, z, ceiling);
        }
        if r.rng.chance(0.3) {
            let spot = r.spot(&table, Dir::PosY);
            r.small_plant_on(&spot, (spot.w / 2.0, spot.d / 2.0), 0.75);
        }
        if rug {
            r.rug(table.expand(r.c(0.75)));
        }
    }
    if r.rng.chance(0.8) {
        let w = r.rng.uniform(1.2, 1.8);
        if let Some(spot) = r.cabinet(w, 0.45, 0.85)
            && r.rng.chance(0.4)
        {
            r.small_plant_on(&spot, (spot.w * 0.25, spot.d / 2.0), 0.85);
        }
    }
    if r.rng.chance(0.3) {
        r.shelving();
    }
    if r.rng.chance(0.7) {
        r.floor_plant(0.5);
    }
    if r.rng.chance(0.3) {
        r.floor_plant(0.4);
    }
    for _ in 0..r.rng.range_i32(1, 2) {
        r.picture(None);
    }
}
