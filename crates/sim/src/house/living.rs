//! Furnishing living rooms, bedrooms, offices and hallways (the rules are listed in
//! [`room`](crate::house::room)).

use crate::category::Category;
use crate::house::frame::{Frame, Rect, Side};
use crate::house::palette::{self as pal, choose};
use crate::house::room::{APRON_M, Pref, Room, apron, blocking, goal_only};
use crate::house::{decor, models};

/// The tv, sofa and coffee table of a living room, as placed: all along-wall and depth values
/// in cells of the tv wall's frame.
#[derive(Debug, Clone, Copy)]
struct Lounge {
    side: Side,
    /// Centre of the group along the tv wall.
    uc: i32,
    /// Distance of the sofa's back from the tv wall.
    back: i32,
    with_table: bool,
    /// Sofa, tv stand and coffee table sizes (along the wall, away from it).
    sofa: (i32, i32),
    stand: (i32, i32),
    table: (i32, i32),
    /// Gap between the coffee table and the sofa.
    gap: i32,
}

impl Lounge {
    fn at(&self, interior: &Rect, u: i32, v: i32, (w, d): (i32, i32)) -> Rect {
        Frame::on_side(interior, self.side, u, v).rect(w, d)
    }

    fn stand_rect(&self, interior: &Rect) -> Rect {
        self.at(interior, self.uc - self.stand.0 / 2, 0, self.stand)
    }

    /// The middle of the stand, where the tv (a goal) stands.
    fn tv_rect(&self, interior: &Rect, half: i32) -> Rect {
        self.at(interior, self.uc - half, self.stand.1 / 2 - 2, (2 * half, 4))
    }

    fn sofa_rect(&self, interior: &Rect) -> Rect {
        self.at(interior, self.uc - self.sofa.0 / 2, self.back - self.sofa.1, self.sofa)
    }

    /// Distance of the coffee table's far edge from the tv wall.
    fn table_v(&self) -> i32 {
        self.back - self.sofa.1 - self.gap - self.table.1
    }

    fn table_rect(&self, interior: &Rect) -> Rect {
        self.at(interior, self.uc - self.table.0 / 2, self.table_v(), self.table)
    }
}

/// Finds a place for the tv, the sofa facing it and the coffee table, trying smaller sofas and
/// shorter viewing distances when the room is tight.
fn place_lounge(r: &mut Room<'_>) -> Option<Lounge> {
    let interior = r.interior();
    for (sofa_m, view) in
        [(r.rng.uniform(1.8, 2.4), (2.0, 2.8)), (1.6, (1.6, 2.4)), (1.4, (1.3, 1.8))]
    {
        let sofa = (r.c(sofa_m), r.cr(0.85, 0.95));
        let stand = (r.cr(1.2, 1.8).min(sofa.0), r.c(0.45));
        let table = (r.cr(0.9, 1.2).min(sofa.0 - r.c(0.4)), r.c(0.55));
        let (gap, walk) = (r.c(0.4), r.c(0.7));
        let step = r.c(0.1);
        let mut cands = Vec::new();
        for side in Side::ALL {
            let (len, depth) = (r.pl.walls.length(side), r.pl.walls.depth(side));
            let mut back = stand.1 + r.cr(view.0, view.1) + sofa.1;
            if depth - back < r.c(0.9) {
                back = depth;
            }
            let span = sofa.0.max(stand.0);
            if back > depth || span > len {
                continue;
            }
            let with_table = back - sofa.1 - gap - table.1 - stand.1 >= walk;
            for uc in (span / 2..=len - (span - span / 2)).step_by(step as usize) {
                let lenf = f64::from(len);
                let mut score =
                    -(f64::from(uc) - lenf / 2.0).abs() / lenf + r.rng.uniform(0.0, 0.4);
                if !r.pl.has_door(side) {
                    score += 0.3;
                }
                if back == depth {
                    score += 0.2;
                }
                for with_table in [with_table, false] {
                    let l = Lounge { side, uc, back, with_table, sofa, stand, table, gap };
                    cands.push((score + if with_table { 0.5 } else { 0.0 }, l));
                }
            }
        }
        let half = r.c(0.3);
        let depth = r.c(APRON_M);
        let pieces = |l: &Lounge| {
            let stand = l.stand_rect(&interior);
            let sofa = l.sofa_rect(&interior);
            let mut v = vec![
                blocking(stand, 1.4, false),
                goal_only(l.tv_rect(&interior, half)),
                blocking(sofa, 0.9, true),
            ];
            let facing = l.side.inward();
            v.extend(apron(&interior, &Frame::for_rect(&stand, facing), l.stand, depth));
            v.extend(apron(&interior, &Frame::for_rect(&sofa, facing.opposite()), l.sofa, depth));
            if l.with_table {
                v.push(blocking(l.table_rect(&interior), 0.45, false));
            }
            v
        };
        if let Some(l) = r.search(cands, pieces) {
            return Some(l);
        }
    }
    None
}

/// Draws a placed lounge and what goes with it: rug, armchair, floor lamp, picture.
fn draw_lounge(r: &mut Room<'_>, l: &Lounge) {
    let interior = r.interior();
    let inward = l.side.inward();
    if l.with_table && r.rng.chance(0.7) {
        let extra = r.c(0.35);
        let size = (l.table.0 + 2 * extra, l.table.1 + l.gap + 2 * extra);
        r.rug(l.at(&interior, l.uc - l.table.0 / 2 - extra, l.table_v() - extra, size));
    }
    let stand = r.spot(&l.stand_rect(&interior), inward);
    models::tv_on_stand(&mut r.p, &stand, &mut r.rng);
    let sofa_rect = l.sofa_rect(&interior);
    let sofa = r.spot(&sofa_rect, inward.opposite());
    let fabric = choose(pal::UPHOLSTERY, &mut r.rng, 8);
    models::sofa(&mut r.p, &sofa, &mut r.rng, Category::Sofa, fabric);
    if l.with_table {
        let spot = r.spot(&l.table_rect(&interior), inward);
        let wood = choose(pal::WOODS, &mut r.rng, 8);
        models::table(&mut r.p, &spot, wood, 0.42);
        if r.rng.chance(0.3) {
            r.small_plant_on(&spot, (spot.w / 2.0, spot.d / 2.0), 0.42);
        }
        if r.rng.chance(0.6) {
            lounge_armchair(r, l);
        }
    }
    if r.rng.chance(0.5) {
        let lw = r.c(0.35);
        let sw = l.sofa.0;
        let u = if r.rng.chance(0.5) { l.uc + sw - sw / 2 + 1 } else { l.uc - sw / 2 - 1 - lw };
        let rect = l.at(&interior, u, l.back - lw, (lw, lw));
        if r.pl.try_place(&[blocking(rect, 1.85, false)]) {
            let spot = r.spot(&rect, inward);
            decor::floor_lamp(&mut r.p, &spot, &mut r.rng);
        }
    }
    if l.back == r.pl.walls.depth(l.side) && r.rng.chance(0.8) {
        let behind =
            r.pl.walls.touching(&sofa_rect, 0).into_iter().find(|t| t.0 == l.side.opposite());
        if let Some(wall) = behind {
            r.picture(Some(wall));
        }
    }
}

pub(crate) fn living_room(r: &mut Room<'_>) {
    if let Some(l) = place_lounge(r) {
        draw_lounge(r, &l);
    } else {
        // A cramped room: a sofa and a tv wherever they fit.
        if let Some((spot, _, _)) = r.against_wall(1.4, 0.85, 0.9, true, Pref::Centre) {
            let fabric = choose(pal::UPHOLSTERY, &mut r.rng, 8);
            models::sofa(&mut r.p, &spot, &mut r.rng, Category::Sofa, fabric);
        }
        stand_with_tv(r, None);
    }
    if r.rng.chance(0.7) {
        r.shelving();
    }
    if r.rng.chance(0.25) {
        let w = r.rng.uniform(1.2, 1.6);
        let ceiling = r.ceiling;
        if let Some((spot, _, _)) = r.against_wall(w, 0.4, ceiling, false, Pref::Centre) {
            models::fireplace(&mut r.p, &spot, &mut r.rng, ceiling);
        }
    }
    if r.rng.chance(0.9) {
        r.floor_plant(0.55);
    }
    if r.rng.chance(0.5) {
        r.floor_plant(0.45);
    }
    if r.rng.chance(0.3) {
        r.chest();
    }
    for _ in 0..r.rng.range_i32(1, 2) {
        r.picture(None);
    }
}

/// An armchair beside the coffee table, facing it.
fn lounge_armchair(r: &mut Room<'_>, l: &Lounge) {
    let interior = r.interior();
    let a = r.c(0.8);
    let v = l.table_v() + l.table.1 / 2 - a / 2;
    let clear = r.c(0.3);
    let cw = l.table.0;
    let u_axis = l.side.inward().clockwise();
    let options =
        [(l.uc + cw - cw / 2 + clear, u_axis.opposite()), (l.uc - cw / 2 - clear - a, u_axis)];
    let first = usize::from(r.rng.chance(0.5));
    for k in 0..2 {
        let (u, facing) = options[(first + k) % 2];
        let rect = Frame::on_side(&interior, l.side, u, v).rect(a, a);
        let mut pieces = vec![blocking(rect, 0.9, true)];
        pieces.extend(apron(&interior, &Frame::for_rect(&rect, facing), (a, a), r.c(0.2)));
        if r.pl.try_place(&pieces) {
            let spot = r.spot(&rect, facing);
            let fabric = choose(pal::UPHOLSTERY, &mut r.rng, 8);
            models::sofa(&mut r.p, &spot, &mut r.rng, Category::Chair, fabric);
            return;
        }
    }
}

/// Which nightstands go with a bed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stands {
    Both,
    Left,
    Right,
    Neither,
}

/// A bed `bw × bd` (cells) with its headboard against a wall and nightstands `ns` either side
/// when they fit; returns where it went.
fn place_bed(
    r: &mut Room<'_>,
    (bw, bd): (i32, i32),
    (nw, nd): (i32, i32),
) -> Option<(Side, i32, Stands)> {
    let interior = r.interior();
    let gap = 1;
    let step = r.c(0.1) as usize;
    let mut cands = Vec::new();
    for side in Side::ALL {
        let len = r.pl.walls.length(side);
        if bw > len {
            continue;
        }
        let door = if r.pl.has_door(side) { -0.3 } else { 0.0 };
        for u in (0..=len - bw).step_by(step) {
            let lenf = f64::from(len);
            let centred = -(f64::from(u) + f64::from(bw) / 2.0 - lenf / 2.0).abs() / lenf * 0.5;
            let left_ok = u - gap - nw >= 0;
            let right_ok = u + bw + gap + nw <= len;
            for (stands, bonus, ok) in [
                (Stands::Both, 1.0, left_ok && right_ok),
                (Stands::Left, 0.5, left_ok),
                (Stands::Right, 0.5, right_ok),
                (Stands::Neither, 0.0, true),
            ] {
                if ok {
                    let score = centred + bonus + door + r.rng.uniform(0.0, 0.3);
                    cands.push((score, (side, u, stands)));
                }
            }
        }
    }
    r.search(cands, |&(side, u, stands)| {
        let at = |u: i32, w: i32, d: i32| Frame::on_side(&interior, side, u, 0).rect(w, d);
        let mut v = vec![blocking(at(u, bw, bd), 1.1, true)];
        if matches!(stands, Stands::Both | Stands::Left) {
            v.push(blocking(at(u - gap - nw, nw, nd), 0.95, false));
        }
        if matches!(stands, Stands::Both | Stands::Right) {
            v.push(blocking(at(u + bw + gap, nw, nd), 0.95, false));
        }
        v
    })
}

pub(crate) fn bedroom(r: &mut Room<'_>) {
    let interior = r.interior();
    let short = interior.width().min(interior.height());
    let double = short >= r.c(2.9) && r.rng.chance(0.85);
    let bw = if double { r.cr(1.4, 1.8) } else { r.cr(0.9, 1.2) };
    let bd = r.cr(2.0, 2.1);
    let (nw, nd) = (r.c(0.45), r.c(0.4));
    let gap = 1;
    let mut bed = (bw, bd);
    let mut found = place_bed(r, bed, (nw, nd));
    if found.is_none() {
        bed = (r.c(0.9), r.c(2.0));
        found = place_bed(r, bed, (nw, nd));
    }
    if let Some((side, u, stands)) = found {
        let (bw, bd) = bed;
        let at = |u: i32, w: i32, d: i32| Frame::on_side(&interior, side, u, 0).rect(w, d);
        let inward = side.inward();
        if r.rng.chance(0.5) {
            let extra = r.c(0.3);
            r.rug(
                Frame::on_side(&interior, side, u - extra, bd / 2)
                    .rect(bw + 2 * extra, bd / 2 + r.c(0.6)),
            );
        }
        let bed = r.spot(&at(u, bw, bd), inward);
        let clothes = r.rng.chance(0.3);
        models::bed(&mut r.p, &bed, &mut r.rng, clothes);
        let wood = choose(pal::WOODS, &mut r.rng, 8);
        let lamp_left = r.rng.chance(0.5);
        if matches!(stands, Stands::Both | Stands::Left) {
            let spot = r.spot(&at(u - gap - nw, nw, nd), inward);
            let lamp = lamp_left || stands == Stands::Left || r.rng.chance(0.6);
            models::nightstand(&mut r.p, &spot, &mut r.rng, wood, lamp);
        }
        if matches!(stands, Stands::Both | Stands::Right) {
            let spot = r.spot(&at(u + bw + gap, nw, nd), inward);
            let lamp = !lamp_left || stands == Stands::Right || r.rng.chance(0.6);
            models::nightstand(&mut r.p, &spot, &mut r.rng, wood, lamp);
        }
        if r.rng.chance(0.8) {
            r.picture(Some((side, u, u + bw)));
        }
        if r.rng.chance(0.15) {
            bedroom_tv(r, side, u + bw / 2);
        }
    }
    if r.rng.chance(0.7) {
        let h = r.rng.uniform(1.9, 2.1).min(r.ceiling - 0.3);
        let w = r.rng.uniform(1.0, 1.6);
        r.cabinet(w, 0.6, h);
    }
    if r.rng.chance(0.6) {
        r.chest();
    }
    if r.rng.chance(0.3) {
        desk_group(r);
    }
    if r.rng.chance(0.2) {
        r.armchair();
    }
    if r.rng.chance(0.5) {
        r.floor_plant(0.45);
    }
    if r.rng.chance(0.4) {
        r.picture(None);
    }
}

/// A tv on a stand against a wall, centred near `near = (side, u)` if given; the tv (a goal)
/// is a strip in the middle of the stand.
fn stand_with_tv(r: &mut Room<'_>, near: Option<(Side, i32)>) {
    let interior = r.interior();
    let (tw, td) = (r.cr(1.0, 1.4), r.c(0.45));
    let cands: Vec<(f64, (Side, i32))> = match near {
        Some((side, uc)) => {
            (-10..=10).map(|k| (-f64::from(k).abs(), (side, uc - tw / 2 + k * 2))).collect()
        }
        None => r.wall_cands(tw, Pref::Centre, true),
    };
    let half = r.c(0.3);
    let depth = r.c(APRON_M);
    let found = r.search(cands, |&(side, u)| {
        let at = |u: i32, v: i32, w: i32, d: i32| Frame::on_side(&interior, side, u, v).rect(w, d);
        let mut v = vec![
            blocking(at(u, 0, tw, td), 1.4, false),
            goal_only(at(u + tw / 2 - half, td / 2 - 2, 2 * half, 4)),
        ];
        v.extend(apron(&interior, &Frame::on_side(&interior, side, u, 0), (tw, td), depth));
        v
    });
    if let Some((side, u)) = found {
        let spot = r.spot(&Frame::on_side(&interior, side, u, 0).rect(tw, td), side.inward());
        models::tv_on_stand(&mut r.p, &spot, &mut r.rng);
    }
}

/// A tv on a stand on the wall opposite the bed, facing it.
fn bedroom_tv(r: &mut Room<'_>, bed_side: Side, bed_uc: i32) {
    let side = bed_side.opposite();
    // Along-wall coordinates run the other way on the opposite wall.
    let uc = r.pl.walls.length(side) - bed_uc;
    stand_with_tv(r, Some((side, uc)));
}

/// A desk against a wall with an office chair in front of it (a goal: its monitor).
fn desk_group(r: &mut Room<'_>) -> bool {
    let interior = r.interior();
    let (dw, dd) = (r.cr(1.2, 1.6), r.cr(0.6, 0.7));
    let cw = r.c(0.55);
    let mon = r.c(models::desk_monitor_depth(f64::from(dd) * r.s()));
    let offset = r.rng.range_i32(-2, 2);
    // One or two monitors (each a goal), as `u` spans in cells.
    let sw = r.cr(0.5, 0.6);
    let monitors = if f64::from(dw) * r.s() >= 1.4 && r.rng.chance(0.35) {
        vec![(dw / 2 - sw, dw / 2), (dw / 2 + 1, dw / 2 + 1 + sw)]
    } else {
        vec![(dw / 2 - sw / 2, dw / 2 - sw / 2 + sw)]
    };
    let walls = r.wall_cands(dw, Pref::Any, true);
    let mut cands: Vec<(f64, (Side, i32, bool))> =
        walls.iter().map(|&(s, (side, u))| (s + 0.5, (side, u, true))).collect();
    cands.extend(walls.iter().map(|&(s, (side, u))| (s - 0.5, (side, u, false))));
    let room_in_front = r.c(0.6);
    let found = r.search(cands, |&(side, u, with_chair)| {
        let at = |u: i32, v: i32, w: i32, d: i32| Frame::on_side(&interior, side, u, v).rect(w, d);
        let mut v = vec![blocking(at(u, 0, dw, dd), 1.2, false)];
        v.extend(monitors.iter().map(|&(a, b)| goal_only(at(u + a, 0, b - a, mon))));
        if with_chair {
            v.push(blocking(at(u + dw / 2 - cw / 2 + offset, dd, cw, cw), 1.0, true));
        } else {
            let f = Frame::on_side(&interior, side, u, 0);
            v.extend(apron(&interior, &f, (dw, dd), room_in_front));
        }
        v
    });
    let Some((side, u, with_chair)) = found else { return false };
    let at = |u: i32, v: i32, w: i32, d: i32| Frame::on_side(&interior, side, u, v).rect(w, d);
    let spot = r.spot(&at(u, 0, dw, dd), side.inward());
    let s = r.s();
    let spans: Vec<(f64, f64)> =
        monitors.iter().map(|&(a, b)| (f64::from(a) * s, f64::from(b) * s)).collect();
    models::desk(&mut r.p, &spot, &mut r.rng, &spans);
    if with_chair {
        let spot = r.spot(&at(u + dw / 2 - cw / 2 + offset, dd, cw, cw), side.inward().opposite());
        models::office_chair(&mut r.p, &spot, &mut r.rng);
    }
    true
}

pub(crate) fn office(r: &mut Room<'_>) {
    desk_group(r);
    r.shelving();
    if r.rng.chance(0.5) {
        r.shelving();
    }
    if r.rng.chance(0.7) {
        r.floor_plant(0.45);
    }
    if r.rng.chance(0.25) {
        if let Some((spot, _, _)) = r.against_wall(1.5, 0.85, 0.9, true, Pref::Any) {
            let fabric = choose(pal::UPHOLSTERY, &mut r.rng, 8);
            models::sofa(&mut r.p, &spot, &mut r.rng, Category::Sofa, fabric);
        }
    } else if r.rng.chance(0.4) {
        r.armchair();
    }
    if r.rng.chance(0.4) {
        r.cabinet(0.8, 0.5, 1.2);
    }
    if r.rng.chance(0.4) {
        r.floor_lamp();
    }
    if r.rng.chance(0.6) {
        r.picture(None);
    }
}

pub(crate) fn hallway(r: &mut Room<'_>) {
    let interior = r.interior();
    let narrow = interior.width().min(interior.height());
    if r.rng.chance(0.6) {
        r.floor_plant(0.4);
    }
    if narrow >= r.c(1.4) && r.rng.chance(0.5) {
        let w = r.rng.uniform(1.0, 1.4);
        if let Some((spot, _, _)) = r.against_wall(w, 0.4, 0.5, false, Pref::Any) {
            models::bench(&mut r.p, &spot, &mut r.rng);
        }
    } else if narrow >= r.c(1.4) && r.rng.chance(0.3) {
        r.chest();
    }
    for _ in 0..r.rng.range_i32(1, 3) {
        r.picture(None);
    }
    if r.rng.chance(0.3) {
        let inset = r.c(0.25);
        let along_x = interior.width() >= interior.height();
        let rect = if along_x {
            Rect::new(
                interior.x0 + r.c(0.5),
                interior.y0 + inset,
                interior.x1 - r.c(0.5),
                interior.y1 - inset,
            )
        } else {
            Rect::new(
                interior.x0 + inset,
                interior.y0 + r.c(0.5),
                interior.x1 - inset,
                interior.y1 - r.c(0.5),
            )
        };
        r.rug(rect);
    }
}
