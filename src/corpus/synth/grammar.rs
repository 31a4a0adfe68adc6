//! Sentence generation: templates with typed slots, filled from small word lists.
//!
//! Templates put keywords (see [`super::lexicon`]) in fixed places and in slots (`{SIZE}`,
//! `{PLACE}`, `{DIR}`, `{PRON}`), and most templates keep keywords at least one word apart so
//! that their gestures have time to happen. A template is a plain string; `{X}` is a slot,
//! anything else is literal text. Punctuation stays attached to the word before it; `,` marks a
//! clause boundary and `.`/`?` the end of the sentence.

use rand::seq::IndexedRandom;
use rand::Rng;

/// One generated sentence: words with their trailing punctuation kept (`"No,"`, `"there."`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Sentence {
    pub words: Vec<String>,
}

impl Sentence {
    pub fn text(&self) -> String {
        self.words.join(" ")
    }

    pub fn is_question(&self) -> bool {
        self.words.last().is_some_and(|w| w.ends_with('?'))
    }
}

const TEMPLATES: &[&str] = &[
    "I believe the {N} is {SIZE}.",
    "You can {V} the {N} over {PLACE}.",
    "We should {V} everything {TIME}.",
    "No, the {N} is {ADJ}.",
    "Maybe the {N} will go {DIR} {TIME}.",
    "Yes, {NAME} {VED} the {ADJ} {N}.",
    "Wait, {PRON} need a {SIZE} {N}.",
    "Stop, that {N} goes {DIR}.",
    "Perhaps the {ADJ} {N} was {ADJ2}.",
    "{NAME} said the {ADJ} {N} is right {PLACE}.",
    "The {N} was {SIZE} and very {ADJ}.",
    "We {VED} a {ADJ} {N} over {PLACE}.",
    "My {N} is {ADJ}, but your {N} is {SIZE}.",
    "Do you really think the {N} is {ADJ}?",
    "Can we {V} the {ADJ} {N} {TIME}?",
    "Look over {PLACE}, the {N} is {ADJ}.",
    "The {ADJ} {N} went {DIR} very {ADV}.",
    "{NAME} {VED} the {N} {TIME}.",
    "The {ADJ} {N} {VED} the {N2} {ADV}.",
    "Please {V} the {N} and {V2} it {DIR}.",
    "That was a {SIZE} {N}, but it was {ADJ}.",
    "They {VED} all the {ADJ} {NS} {TIME}.",
    "I {VED} the {N} {ADV} {TIME}.",
    "You never {V} the {ADJ} {N}.",
    "Nobody {VED} the {N} {TIME}.",
    "The {N} is not {ADJ} at all.",
    "Our {N} is {SIZE}, and the {N2} is {ADJ}.",
    "I have an idea for the {ADJ} {N}.",
    "Tell me about the {ADJ} {N}.",
    "Everything in the {N} was {ADJ}.",
    "The {N} is {PLACE}, and the {N2} is over {PLACE2}.",
    "{NAME} wants to {V} the {N} {TIME}.",
    "Move the {N} {DIR} a {SIZE} bit.",
    "Let us {V} the {N} {TIME}.",
    "The {NS} were {ADJ} and {ADJ2} {TIME}.",
    "Who can {V} the {ADJ} {N}?",
    "It is a {ADJ} {N} with a {ADJ2} {N2}.",
    "Yes, the {N} was really {ADJ}.",
    "They know the {N} is {ADJ}.",
    "The {N} was so {SIZE} that {NAME} {VED} it.",
];

const NOUNS: &[(&str, &str)] = &[
    ("box", "boxes"),
    ("plan", "plans"),
    ("table", "tables"),
    ("window", "windows"),
    ("door", "doors"),
    ("garden", "gardens"),
    ("river", "rivers"),
    ("story", "stories"),
    ("picture", "pictures"),
    ("road", "roads"),
    ("house", "houses"),
    ("bridge", "bridges"),
    ("letter", "letters"),
    ("city", "cities"),
    ("machine", "machines"),
    ("song", "songs"),
    ("chair", "chairs"),
    ("ladder", "ladders"),
    ("bottle", "bottles"),
    ("mountain", "mountains"),
    ("problem", "problems"),
    ("answer", "answers"),
    ("market", "markets"),
    ("project", "projects"),
    ("phone", "phones"),
    ("train", "trains"),
    ("lamp", "lamps"),
    ("paper", "papers"),
    ("wall", "walls"),
    ("engine", "engines"),
];

const ADJECTIVES: &[&str] = &[
    "red",
    "new",
    "old",
    "simple",
    "strange",
    "good",
    "important",
    "different",
    "beautiful",
    "quiet",
    "heavy",
    "bright",
    "warm",
    "broken",
    "careful",
    "famous",
    "early",
    "perfect",
    "green",
    "empty",
];

const SIZES: &[&str] = &["big", "small", "huge", "tiny", "little"];

const VERBS: &[(&str, &str)] = &[
    ("build", "built"),
    ("move", "moved"),
    ("open", "opened"),
    ("carry", "carried"),
    ("find", "found"),
    ("fix", "fixed"),
    ("paint", "painted"),
    ("show", "showed"),
    ("bring", "brought"),
    ("check", "checked"),
    ("clean", "cleaned"),
    ("finish", "finished"),
    ("follow", "followed"),
    ("watch", "watched"),
    ("visit", "visited"),
    ("change", "changed"),
    ("hold", "held"),
    ("lift", "lifted"),
    ("turn", "turned"),
    ("push", "pushed"),
];

const TIMES: &[&str] = &[
    "today",
    "tomorrow",
    "again",
    "later",
    "yesterday",
    "tonight",
    "soon",
    "every morning",
    "last week",
    "next year",
];

const ADVERBS: &[&str] = &[
    "quickly",
    "slowly",
    "carefully",
    "easily",
    "suddenly",
    "quietly",
    "together",
    "completely",
];

const NAMES: &[&str] = &["Anna", "David", "Maria", "Peter", "Sarah", "Thomas"];
const PLACES: &[&str] = &["here", "there"];
const DIRECTIONS: &[&str] = &["up", "down"];
const PRONOUNS: &[&str] = &["I", "you", "we"];

/// Every distinct word the grammar can produce (lower case, no punctuation), for tests and docs.
pub fn vocabulary() -> Vec<String> {
    let mut words: Vec<String> = Vec::new();
    let mut add = |s: &str| {
        for w in s.split_whitespace() {
            let w = super::lexicon::normalize(w);
            if !w.is_empty() {
                words.push(w);
            }
        }
    };
    for t in TEMPLATES {
        for part in t.split_whitespace().filter(|p| !p.contains('{')) {
            add(part);
        }
    }
    for (s, p) in NOUNS.iter().chain(VERBS) {
        add(s);
        add(p);
    }
    for list in [
        ADJECTIVES, SIZES, TIMES, ADVERBS, NAMES, PLACES, DIRECTIONS, PRONOUNS,
    ] {
        list.iter().for_each(|w| add(w));
    }
    words.sort_unstable();
    words.dedup();
    words
}

/// Draws one sentence.
pub fn sentence<R: Rng>(rng: &mut R) -> Sentence {
    let template = TEMPLATES.choose(rng).copied().unwrap_or(TEMPLATES[0]);
    fill(template, rng)
}

/// Fills a template's slots. Slots that occur twice in a template (`{N}` and `{N2}`) are drawn
/// so that the second differs from the first.
fn fill<R: Rng>(template: &str, rng: &mut R) -> Sentence {
    let mut words = Vec::new();
    let mut used: Vec<String> = Vec::new();
    for part in template.split_whitespace() {
        let Some(open) = part.find('{') else {
            words.push(part.to_string());
            continue;
        };
        let close = part.find('}').unwrap_or(part.len());
        let prefix = &part[..open];
        let slot = &part[open + 1..close];
        let suffix = part.get(close + 1..).unwrap_or("");
        let value = draw_distinct(slot.trim_end_matches('2'), rng, &used);
        used.push(value.clone());
        let mut pieces: Vec<String> = value.split_whitespace().map(str::to_string).collect();
        if let Some(first) = pieces.first_mut() {
            *first = format!("{prefix}{first}");
        }
        if let Some(last) = pieces.last_mut() {
            last.push_str(suffix);
        }
        words.extend(pieces);
    }
    // A sentence starts with a capital letter, like the templates do.
    if let Some(first) = words.first_mut() {
        let mut c = first.chars();
        if let Some(h) = c.next() {
            *first = h.to_uppercase().chain(c).collect();
        }
    }
    Sentence { words }
}

fn draw_distinct<R: Rng>(slot: &str, rng: &mut R, used: &[String]) -> String {
    for _ in 0..8 {
        let v = draw(slot, rng);
        if !used.contains(&v) {
            return v;
        }
    }
    draw(slot, rng)
}

fn draw<R: Rng>(slot: &str, rng: &mut R) -> String {
    let pick = |list: &[&str], rng: &mut R| list.choose(rng).copied().unwrap_or("").to_string();
    match slot {
        "N" => NOUNS.choose(rng).map(|n| n.0).unwrap_or("box").to_string(),
        "NS" => NOUNS
            .choose(rng)
            .map(|n| n.1)
            .unwrap_or("boxes")
            .to_string(),
        "V" => VERBS.choose(rng).map(|v| v.0).unwrap_or("move").to_string(),
        "VED" => VERBS
            .choose(rng)
            .map(|v| v.1)
            .unwrap_or("moved")
            .to_string(),
        "ADJ" => pick(ADJECTIVES, rng),
        "SIZE" => pick(SIZES, rng),
        "TIME" => pick(TIMES, rng),
        "ADV" => pick(ADVERBS, rng),
        "NAME" => pick(NAMES, rng),
        "PLACE" => pick(PLACES, rng),
        "DIR" => pick(DIRECTIONS, rng),
        "PRON" => pick(PRONOUNS, rng),
        // Unknown slots cannot occur (the templates are fixed); the test below checks that.
        _ => slot.to_lowercase(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn all_templates_fill_without_leftover_slots() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for t in TEMPLATES {
            let s = fill(t, &mut rng);
            let text = s.text();
            assert!(!text.contains('{') && !text.contains('}'), "{text}");
            assert!(text.ends_with('.') || text.ends_with('?'), "{text}");
            for w in &s.words {
                assert!(w.chars().any(char::is_alphabetic), "{text}");
                let n = super::super::lexicon::normalize(w);
                assert!(vocabulary().contains(&n), "{n} not in vocabulary");
            }
        }
    }

    #[test]
    fn same_seed_same_sentences() {
        let a: Vec<_> = {
            let mut r = ChaCha8Rng::seed_from_u64(9);
            (0..20).map(|_| sentence(&mut r)).collect()
        };
        let b: Vec<_> = {
            let mut r = ChaCha8Rng::seed_from_u64(9);
            (0..20).map(|_| sentence(&mut r)).collect()
        };
        assert_eq!(a, b);
    }

    #[test]
    fn most_sentences_hold_a_keyword() {
        let mut r = ChaCha8Rng::seed_from_u64(1);
        let with = (0..200)
            .filter(|_| {
                sentence(&mut r)
                    .words
                    .iter()
                    .any(|w| super::super::lexicon::keyword(w).is_some())
            })
            .count();
        assert!(with > 120, "{with} of 200");
    }
}
