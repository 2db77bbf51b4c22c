//! Colour palettes: plausible materials for walls, floors and furniture.
//!
//! Every colour a house uses is drawn from one of these tables and then varied slightly per
//! object ([`vary`]), so two sofas are both sofa-coloured but rarely identical.

use crate::category::RoomType;
use crate::rng::Rng;
use crate::scene::{Material, Texture};

/// A material with `color` nudged by up to `amount` per channel (a shared shift plus a little
/// per-channel noise), so objects of one palette entry still differ.
pub(crate) fn vary(material: Material, rng: &mut Rng, amount: i32) -> Material {
    let shift = rng.range_i32(-amount, amount);
    let mut color = material.color;
    for c in &mut color {
        let noise = rng.range_i32(-amount / 3, amount / 3);
        *c = (i32::from(*c) + shift + noise).clamp(0, 255) as u8;
    }
    Material::new(color, material.texture)
}

/// Picks a palette entry and varies it.
pub(crate) fn choose(table: &[Material], rng: &mut Rng, amount: i32) -> Material {
    let m = rng.pick_copy(table, table.first().copied().unwrap_or(WHITE_PAINT));
    vary(m, rng, amount)
}

const fn m(color: [u8; 3], texture: Texture) -> Material {
    Material::new(color, texture)
}

pub(crate) const WHITE_PAINT: Material = m([240, 240, 236], Texture::Paint);
pub(crate) const CEILING: Material = m([246, 246, 244], Texture::Paint);
pub(crate) const EXTERIOR: Material = m([196, 188, 176], Texture::Stone);
pub(crate) const GLASS: Material = m([170, 205, 225], Texture::Glass);
pub(crate) const SCREEN: Material = m([14, 16, 22], Texture::Glass);
pub(crate) const BLACK_METAL: Material = m([38, 38, 42], Texture::Metal);
pub(crate) const STEEL: Material = m([172, 175, 180], Texture::Metal);
pub(crate) const CHROME: Material = m([205, 208, 212], Texture::Metal);
pub(crate) const CERAMIC: Material = m([246, 246, 243], Texture::Ceramic);
pub(crate) const WATER: Material = m([150, 192, 214], Texture::Glass);
pub(crate) const SOIL: Material = m([72, 52, 36], Texture::Stone);
pub(crate) const WARM_LIGHT: Material = m([250, 232, 180], Texture::Fabric);
pub(crate) const MATTRESS: Material = m([244, 242, 236], Texture::Fabric);
pub(crate) const FIREBOX: Material = m([30, 26, 24], Texture::Stone);
pub(crate) const EMBER: Material = m([220, 110, 40], Texture::Stone);

/// Interior wall paints.
pub(crate) const WALL_PAINTS: &[Material] = &[
    m([236, 233, 226], Texture::Paint),
    m([222, 220, 214], Texture::Paint),
    m([228, 218, 198], Texture::Paint),
    m([206, 219, 228], Texture::Paint),
    m([212, 224, 206], Texture::Paint),
    m([240, 228, 202], Texture::Paint),
    m([226, 210, 206], Texture::Paint),
];

/// Bathroom and kitchen wall tiles.
pub(crate) const WALL_TILES: &[Material] = &[
    m([232, 236, 238], Texture::Tile),
    m([204, 222, 230], Texture::Tile),
    m([226, 226, 218], Texture::Tile),
    m([196, 214, 200], Texture::Tile),
];

/// Wooden floors (living rooms, bedrooms, offices, dining rooms, hallways).
pub(crate) const WOOD_FLOORS: &[Material] = &[
    m([176, 128, 84], Texture::Wood),
    m([150, 104, 68], Texture::Wood),
    m([196, 158, 112], Texture::Wood),
    m([120, 84, 56], Texture::Wood),
    m([206, 182, 146], Texture::Wood),
];

/// Tiled floors (bathrooms, kitchens).
pub(crate) const TILE_FLOORS: &[Material] = &[
    m([214, 212, 206], Texture::Tile),
    m([188, 184, 176], Texture::Tile),
    m([150, 150, 152], Texture::Tile),
    m([200, 190, 170], Texture::Tile),
    m([226, 226, 228], Texture::Tile),
];

/// Stone floors (hallways sometimes).
pub(crate) const STONE_FLOORS: &[Material] =
    &[m([170, 166, 158], Texture::Stone), m([190, 180, 164], Texture::Stone)];

/// Furniture woods.
pub(crate) const WOODS: &[Material] = &[
    m([196, 160, 112], Texture::Wood),
    m([150, 108, 70], Texture::Wood),
    m([110, 76, 50], Texture::Wood),
    m([78, 56, 40], Texture::Wood),
    m([214, 190, 150], Texture::Wood),
];

/// Painted furniture (white, grey, sage, navy).
pub(crate) const FURNITURE_PAINTS: &[Material] = &[
    m([238, 238, 234], Texture::Paint),
    m([196, 198, 198], Texture::Paint),
    m([150, 168, 150], Texture::Paint),
    m([62, 74, 104], Texture::Paint),
    m([90, 90, 94], Texture::Paint),
];

/// Sofa and armchair upholstery.
pub(crate) const UPHOLSTERY: &[Material] = &[
    m([118, 120, 126], Texture::Fabric),
    m([64, 84, 134], Texture::Fabric),
    m([124, 84, 58], Texture::Fabric),
    m([84, 112, 86], Texture::Fabric),
    m([184, 170, 146], Texture::Fabric),
    m([142, 56, 56], Texture::Fabric),
    m([70, 70, 76], Texture::Fabric),
];

/// Cushion and pillow covers (bright accents).
pub(crate) const ACCENTS: &[Material] = &[
    m([226, 178, 64], Texture::Fabric),
    m([212, 96, 82], Texture::Fabric),
    m([88, 156, 170], Texture::Fabric),
    m([236, 230, 214], Texture::Fabric),
    m([150, 92, 150], Texture::Fabric),
    m([120, 170, 96], Texture::Fabric),
];

/// Blankets and bedspreads.
pub(crate) const BLANKETS: &[Material] = &[
    m([44, 60, 108], Texture::Fabric),
    m([56, 128, 132], Texture::Fabric),
    m([204, 160, 64], Texture::Fabric),
    m([192, 118, 130], Texture::Fabric),
    m([128, 130, 136], Texture::Fabric),
    m([90, 122, 82], Texture::Fabric),
    m([160, 60, 56], Texture::Fabric),
];

/// Rugs.
pub(crate) const RUGS: &[Material] = &[
    m([156, 62, 54], Texture::Fabric),
    m([60, 78, 120], Texture::Fabric),
    m([200, 186, 156], Texture::Fabric),
    m([110, 110, 104], Texture::Fabric),
    m([170, 130, 80], Texture::Fabric),
];

/// Leaves.
pub(crate) const LEAVES: &[Material] = &[
    m([52, 118, 50], Texture::Leaf),
    m([72, 142, 60], Texture::Leaf),
    m([38, 96, 44], Texture::Leaf),
    m([96, 150, 70], Texture::Leaf),
];

/// Plant pots.
pub(crate) const POTS: &[Material] = &[
    m([176, 88, 58], Texture::Ceramic),
    m([186, 100, 66], Texture::Ceramic),
    m([236, 234, 228], Texture::Ceramic),
    m([70, 72, 76], Texture::Ceramic),
    m([150, 140, 126], Texture::Stone),
];

/// Countertops.
pub(crate) const COUNTERTOPS: &[Material] = &[
    m([60, 60, 62], Texture::Stone),
    m([226, 224, 218], Texture::Stone),
    m([150, 140, 128], Texture::Stone),
    m([176, 134, 92], Texture::Wood),
];

/// Book spines.
pub(crate) const BOOKS: &[Material] = &[
    m([168, 40, 40], Texture::Paint),
    m([40, 70, 140], Texture::Paint),
    m([40, 120, 70], Texture::Paint),
    m([220, 180, 60], Texture::Paint),
    m([230, 226, 210], Texture::Paint),
    m([60, 50, 46], Texture::Paint),
    m([200, 100, 40], Texture::Paint),
    m([110, 60, 120], Texture::Paint),
];

/// Picture frames.
pub(crate) const PICTURE_FRAMES: &[Material] = &[
    m([30, 30, 32], Texture::Paint),
    m([190, 150, 70], Texture::Metal),
    m([120, 84, 54], Texture::Wood),
    m([240, 240, 238], Texture::Paint),
];

/// Picture contents (sky, sea, fields, sunsets, abstract blocks).
pub(crate) const ART: &[Material] = &[
    m([120, 170, 220], Texture::Paint),
    m([40, 90, 160], Texture::Paint),
    m([90, 150, 70], Texture::Paint),
    m([230, 170, 80], Texture::Paint),
    m([210, 80, 60], Texture::Paint),
    m([240, 220, 190], Texture::Paint),
    m([60, 60, 70], Texture::Paint),
    m([150, 100, 160], Texture::Paint),
];

/// Towels and clothes.
pub(crate) const TEXTILES: &[Material] = &[
    m([250, 250, 248], Texture::Fabric),
    m([120, 170, 200], Texture::Fabric),
    m([230, 190, 120], Texture::Fabric),
    m([200, 120, 130], Texture::Fabric),
    m([110, 160, 120], Texture::Fabric),
    m([70, 80, 120], Texture::Fabric),
];

/// Door frames.
pub(crate) const DOOR_FRAMES: &[Material] = &[
    m([244, 242, 236], Texture::Paint),
    m([150, 108, 70], Texture::Wood),
    m([196, 160, 112], Texture::Wood),
    m([92, 70, 52], Texture::Wood),
];

/// Fridge bodies.
pub(crate) const FRIDGES: &[Material] = &[
    m([242, 242, 240], Texture::Metal),
    m([180, 182, 186], Texture::Metal),
    m([60, 62, 66], Texture::Metal),
];

/// Lamp shades.
pub(crate) const SHADES: &[Material] = &[
    m([246, 236, 210], Texture::Fabric),
    m([236, 226, 200], Texture::Fabric),
    m([250, 246, 236], Texture::Fabric),
    m([214, 190, 150], Texture::Fabric),
];

/// Fireplace surrounds.
pub(crate) const FIREPLACE_STONE: &[Material] = &[
    m([150, 142, 132], Texture::Stone),
    m([176, 96, 76], Texture::Stone),
    m([226, 224, 218], Texture::Stone),
];

/// The surfaces of one room: wall paint (or tile), floor and ceiling.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RoomStyle {
    pub(crate) wall: Material,
    pub(crate) floor: Material,
    pub(crate) ceiling: Material,
}

/// A room's surfaces: wood floors in living rooms, bedrooms, offices and dining rooms; tiles in
/// bathrooms and kitchens; tiled walls in bathrooms and often kitchens.
pub(crate) fn room_style(t: RoomType, rng: &mut Rng) -> RoomStyle {
    let (walls, floors): (&[Material], &[Material]) = match t {
        RoomType::Bathroom => (WALL_TILES, TILE_FLOORS),
        RoomType::Kitchen => (if rng.chance(0.5) { WALL_TILES } else { WALL_PAINTS }, TILE_FLOORS),
        RoomType::Hallway => {
            (WALL_PAINTS, if rng.chance(0.3) { STONE_FLOORS } else { WOOD_FLOORS })
        }
        _ => (WALL_PAINTS, WOOD_FLOORS),
    };
    RoomStyle { wall: choose(walls, rng, 6), floor: choose(floors, rng, 8), ceiling: CEILING }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vary_stays_near_the_base_colour() {
        let mut rng = Rng::new(5);
        for _ in 0..100 {
            let v = vary(m([250, 5, 128], Texture::Wood), &mut rng, 12);
            assert!(v.color[0] >= 234 && v.color[1] <= 21 && v.color[2].abs_diff(128) <= 16);
            assert_eq!(v.texture, Texture::Wood);
        }
    }
}
