//! The keyword lexicon: which words trigger which semantic gesture.
//!
//! Matching is on the lower-cased word with surrounding punctuation removed. Every gesture kind
//! has at least one trigger word; the table is the single source of truth for the generator, the
//! grammar (which draws keyword slots from it) and `docs/SYNTHETIC_SPEAKER.md`.

use serde::Serialize;

/// A semantic gesture, one per keyword class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GestureKind {
    /// "I", "me", "my": the dominant hand's fingers touch the chest.
    PointSelf,
    /// "you", "your": the dominant arm points forward at the listener.
    PointForward,
    /// "we", "us", "our": both hands come to the chest.
    Inclusive,
    /// "big", "huge", "everything", "all": both arms spread wide.
    Spread,
    /// "small", "little", "tiny": both hands close together in front of the belly.
    Small,
    /// "no", "not", "never": the head shakes (yaw left, right, left, centre).
    HeadShake,
    /// "yes": the head nods twice.
    HeadNod,
    /// "think", "know", "idea": the dominant hand goes to the temple.
    Think,
    /// "here": the dominant hand points down into the near space in front.
    PointDown,
    /// "there": the dominant arm points away, forward and out to the side.
    PointAway,
    /// "up", "high": the dominant hand rises above the head.
    RaiseUp,
    /// "down", "low": the dominant hand, palm down, presses down to hip height.
    PressDown,
    /// "stop", "wait": the dominant palm faces forward, fingers up.
    Stop,
    /// "maybe", "perhaps": both shoulders rise, palms turn up, the head tilts.
    Shrug,
}

impl GestureKind {
    pub const ALL: [GestureKind; 14] = [
        GestureKind::PointSelf,
        GestureKind::PointForward,
        GestureKind::Inclusive,
        GestureKind::Spread,
        GestureKind::Small,
        GestureKind::HeadShake,
        GestureKind::HeadNod,
        GestureKind::Think,
        GestureKind::PointDown,
        GestureKind::PointAway,
        GestureKind::RaiseUp,
        GestureKind::PressDown,
        GestureKind::Stop,
        GestureKind::Shrug,
    ];

    /// The snake_case name used in `NAME.rules.json`.
    pub fn name(self) -> &'static str {
        match self {
            GestureKind::PointSelf => "point_self",
            GestureKind::PointForward => "point_forward",
            GestureKind::Inclusive => "inclusive",
            GestureKind::Spread => "spread",
            GestureKind::Small => "small",
            GestureKind::HeadShake => "head_shake",
            GestureKind::HeadNod => "head_nod",
            GestureKind::Think => "think",
            GestureKind::PointDown => "point_down",
            GestureKind::PointAway => "point_away",
            GestureKind::RaiseUp => "raise_up",
            GestureKind::PressDown => "press_down",
            GestureKind::Stop => "stop",
            GestureKind::Shrug => "shrug",
        }
    }
}

/// Every keyword and its gesture, in documentation order.
pub const KEYWORDS: &[(&str, GestureKind)] = &[
    ("i", GestureKind::PointSelf),
    ("me", GestureKind::PointSelf),
    ("my", GestureKind::PointSelf),
    ("you", GestureKind::PointForward),
    ("your", GestureKind::PointForward),
    ("we", GestureKind::Inclusive),
    ("us", GestureKind::Inclusive),
    ("our", GestureKind::Inclusive),
    ("big", GestureKind::Spread),
    ("huge", GestureKind::Spread),
    ("everything", GestureKind::Spread),
    ("all", GestureKind::Spread),
    ("small", GestureKind::Small),
    ("little", GestureKind::Small),
    ("tiny", GestureKind::Small),
    ("no", GestureKind::HeadShake),
    ("not", GestureKind::HeadShake),
    ("never", GestureKind::HeadShake),
    ("yes", GestureKind::HeadNod),
    ("think", GestureKind::Think),
    ("know", GestureKind::Think),
    ("idea", GestureKind::Think),
    ("here", GestureKind::PointDown),
    ("there", GestureKind::PointAway),
    ("up", GestureKind::RaiseUp),
    ("high", GestureKind::RaiseUp),
    ("down", GestureKind::PressDown),
    ("low", GestureKind::PressDown),
    ("stop", GestureKind::Stop),
    ("wait", GestureKind::Stop),
    ("maybe", GestureKind::Shrug),
    ("perhaps", GestureKind::Shrug),
];

/// The word as the lexicon sees it: lower case, letters and apostrophes only.
pub fn normalize(word: &str) -> String {
    word.chars()
        .filter(|c| c.is_alphabetic() || *c == '\'')
        .flat_map(char::to_lowercase)
        .collect()
}

/// The gesture a word triggers, if it is a keyword.
pub fn keyword(word: &str) -> Option<GestureKind> {
    let w = normalize(word);
    KEYWORDS.iter().find(|(k, _)| *k == w).map(|(_, g)| *g)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_gesture_has_a_trigger_and_there_are_enough_keywords() {
        assert!(KEYWORDS.len() >= 12);
        for g in GestureKind::ALL {
            assert!(
                KEYWORDS.iter().any(|(_, k)| *k == g),
                "{g:?} has no keyword"
            );
        }
    }

    #[test]
    fn lookup_ignores_case_and_punctuation() {
        assert_eq!(keyword("I"), Some(GestureKind::PointSelf));
        assert_eq!(keyword("Everything,"), Some(GestureKind::Spread));
        assert_eq!(keyword("there."), Some(GestureKind::PointAway));
        assert_eq!(keyword("box"), None);
    }

    #[test]
    fn names_are_distinct() {
        let mut names: Vec<_> = GestureKind::ALL.iter().map(|g| g.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), GestureKind::ALL.len());
    }
}
