//! Object categories and room types.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::SimError;

macro_rules! named_enum {
    (
        $(#[$meta:meta])*
        pub enum $name:ident { $( $(#[$vmeta:meta])* $variant:ident => $text:literal, )* }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        pub enum $name { $( $(#[$vmeta])* $variant, )* }

        impl $name {
            /// Every value, in declaration order.
            pub const ALL: &'static [$name] = &[$($name::$variant),*];

            /// The `snake_case` name used in files, episodes and prompts.
            pub const fn as_str(self) -> &'static str {
                match self { $($name::$variant => $text,)* }
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl FromStr for $name {
            type Err = SimError;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                Self::ALL.iter().copied().find(|v| v.as_str() == s).ok_or_else(|| {
                    SimError::UnknownName {
                        kind: stringify!($name),
                        name: s.to_owned(),
                        expected: Self::ALL.iter().map(|v| v.as_str()).collect::<Vec<_>>().join(", "),
                    }
                })
            }
        }
    };
}

named_enum! {
    /// What an object instance is. Names follow HM3D's six ObjectNav goals and MP3D's 21
    /// ObjectNav categories where they fit; structure (walls, floor, ceiling) is a category too.
    pub enum Category {
        /// A wall segment of the house.
        Wall => "wall",
        /// The floor slab.
        Floor => "floor",
        /// The ceiling slab.
        Ceiling => "ceiling",
        /// A door frame or door leaf.
        Door => "door",
        /// A window in a wall.
        Window => "window",
        /// HM3D goal.
        Chair => "chair",
        /// HM3D goal.
        Bed => "bed",
        /// HM3D goal (a potted plant).
        Plant => "plant",
        /// HM3D goal.
        Toilet => "toilet",
        /// HM3D goal (a television or monitor).
        TvMonitor => "tv_monitor",
        /// HM3D goal (a couch).
        Sofa => "sofa",
        /// MP3D category.
        Table => "table",
        /// MP3D category.
        Picture => "picture",
        /// MP3D category.
        Cabinet => "cabinet",
        /// MP3D category.
        Cushion => "cushion",
        /// MP3D category.
        ChestOfDrawers => "chest_of_drawers",
        /// MP3D category.
        Sink => "sink",
        /// MP3D category.
        Stool => "stool",
        /// MP3D category.
        Towel => "towel",
        /// MP3D category.
        Shower => "shower",
        /// MP3D category.
        Bathtub => "bathtub",
        /// MP3D category (a kitchen counter).
        Counter => "counter",
        /// MP3D category.
        Fireplace => "fireplace",
        /// MP3D category (benches, ottomans).
        Seating => "seating",
        /// MP3D category.
        Clothes => "clothes",
        /// Book shelves and open shelving.
        Shelving => "shelving",
        /// A bedside table.
        Nightstand => "nightstand",
        /// A floor or table lamp.
        Lamp => "lamp",
        /// A fridge.
        Refrigerator => "refrigerator",
        /// A desk.
        Desk => "desk",
        /// A kitchen stove or oven.
        Stove => "stove",
        /// A rug or carpet lying on the floor (navigable).
        Rug => "rug",
    }
}

/// The six HM3D ObjectNav goal categories, in task-id order (`chair:0 … sofa:5`).
pub const HM3D_GOAL_CATEGORIES: [Category; 6] = [
    Category::Chair,
    Category::Bed,
    Category::Plant,
    Category::Toilet,
    Category::TvMonitor,
    Category::Sofa,
];

impl Category {
    /// Whether this is wall, floor, ceiling, door or window (part of the house, not furniture).
    pub const fn is_structure(self) -> bool {
        matches!(
            self,
            Category::Wall
                | Category::Floor
                | Category::Ceiling
                | Category::Door
                | Category::Window
        )
    }

    /// The HM3D ObjectNav task id (0–5) of a goal category.
    pub fn hm3d_task_id(self) -> Option<u32> {
        HM3D_GOAL_CATEGORIES.iter().position(|&c| c == self).map(|i| i as u32)
    }
}

named_enum! {
    /// What a room is used for.
    pub enum RoomType {
        /// Bedroom: bed, nightstands, chest of drawers, lamp, wardrobe (cabinet).
        Bedroom => "bedroom",
        /// Bathroom: toilet, sink, bathtub or shower, towel.
        Bathroom => "bathroom",
        /// Kitchen: counters, sink, stove, refrigerator, stools.
        Kitchen => "kitchen",
        /// Living room: sofa facing a tv, coffee table, plant, armchair, shelving.
        LivingRoom => "living_room",
        /// Dining room: table and chairs, cabinet, plant.
        DiningRoom => "dining_room",
        /// Office: desk, chair, shelving, monitor.
        Office => "office",
        /// Hallway: connects rooms; a plant or a picture at most.
        Hallway => "hallway",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for &c in Category::ALL {
            assert_eq!(c.as_str().parse::<Category>().unwrap(), c);
            assert_eq!(serde_json::to_string(&c).unwrap(), format!("\"{}\"", c.as_str()));
        }
        for &r in RoomType::ALL {
            assert_eq!(r.as_str().parse::<RoomType>().unwrap(), r);
        }
        let err = "couch".parse::<Category>().unwrap_err();
        assert!(err.to_string().starts_with("unknown Category \"couch\", expected one of wall,"));
    }

    #[test]
    fn hm3d_ids_are_in_task_order() {
        assert_eq!(Category::Chair.hm3d_task_id(), Some(0));
        assert_eq!(Category::Sofa.hm3d_task_id(), Some(5));
        assert_eq!(Category::Table.hm3d_task_id(), None);
        assert!(Category::Wall.is_structure() && !Category::Bed.is_structure());
    }
}
