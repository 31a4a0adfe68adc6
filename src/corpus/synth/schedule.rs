//! The gesture rules: from a take's words to timed gesture events on three limbs (right arm,
//! left arm, head) and the limb tracks that perform them.
//!
//! Every gesture has four phases on each limb it uses: *preparation* (a transition from wherever
//! the limb is to the gesture's start pose), *stroke* (one or more transitions through the
//! gesture's key poses), *hold* (the last key pose held) and *retraction* (a transition back to
//! rest). When the next gesture on the limb starts too soon for a retraction and a rest, the limb
//! goes straight from its hold into the next preparation (co-articulation) and the retraction is
//! absent. The stroke's speed peak — the middle of its main transition — is placed on the word's
//! stressed syllable. Candidates are taken in time order; keywords are never blocked by beats
//! (a beat that would make the next keyword gesture impossible is dropped).

use super::lexicon::GestureKind;
use super::poses::{self, LimbPose, Shape, Use, ARM_READY, ARM_REST, BEAT_DROP, BEAT_LIFT};
use super::speech::Word;
use super::style::{Handedness, Style};
use super::track::{Track, PEAK_RATE};
use rand::Rng;

/// Every transition's per-joint peak rate (Euler L1, degrees per second): 5° a frame at 60 fps.
pub const OMEGA_MAX: f64 = 300.0;
/// Beat preparations and all retractions keep the sum of their joints' peak rates below this, so
/// that a beat's stroke is the fastest thing in its span.
pub const OMEGA_SLOW: f64 = 250.0;
/// Nominal phase durations at tempo 1, seconds.
pub const PREP_S: f64 = 0.45;
pub const RETRACT_S: f64 = 0.55;
pub const BEAT_PREP_S: f64 = 0.20;
pub const BEAT_STROKE_S: f64 = 0.16;
pub const BEAT_HOLD_S: f64 = 0.10;
pub const KEYWORD_HOLD_S: f64 = 0.20;
/// A keyword's hold lasts at least until this long after its word ends.
pub const HOLD_AFTER_WORD_S: f64 = 0.10;
/// The shortest hold when co-articulating into the next gesture, and the shortest rest between
/// a retraction and the next preparation.
pub const HOLD_MIN_S: f64 = 0.08;
pub const REST_MIN_S: f64 = 0.30;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limb {
    Right,
    Left,
    Head,
}

impl Limb {
    pub fn index(self) -> usize {
        match self {
            Limb::Right => 0,
            Limb::Left => 1,
            Limb::Head => 2,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Limb::Right => "right",
            Limb::Left => "left",
            Limb::Head => "head",
        }
    }

    fn rest(self) -> LimbPose {
        match self {
            Limb::Head => poses::HEAD_NEUTRAL,
            Limb::Right => ARM_REST,
            Limb::Left => poses::mirror(&ARM_REST),
        }
    }

    /// A right-arm pose as this limb performs it.
    fn side(self, p: &LimbPose) -> LimbPose {
        if self == Limb::Left {
            poses::mirror(p)
        } else {
            *p
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Beat,
    Keyword(GestureKind),
}

/// Phase spans in seconds; `retraction` is `None` when the limb co-articulated into the next
/// gesture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phases {
    pub preparation: (f64, f64),
    pub stroke: (f64, f64),
    pub hold: (f64, f64),
    pub retraction: Option<(f64, f64)>,
}

impl Phases {
    pub fn start(&self) -> f64 {
        self.preparation.0
    }

    pub fn end(&self) -> f64 {
        self.retraction.map_or(self.hold.1, |r| r.1)
    }
}

/// One performed gesture. `phases` are those of the first limb in `limbs`; `limb_phases` has
/// every limb's (the limbs share the stroke but may prepare, hold and retract differently).
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    pub kind: Kind,
    pub word_index: usize,
    pub word: String,
    /// The stroke's speed peak: the word's stressed-syllable time.
    pub time: f64,
    pub limbs: Vec<Limb>,
    pub phases: Phases,
    pub limb_phases: Vec<(Limb, Phases)>,
}

/// A keyword whose gesture could not be fitted, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Skipped {
    pub word_index: usize,
    pub word: String,
    pub gesture: GestureKind,
    pub reason: &'static str,
}

/// The rules' outcome for a take.
#[derive(Debug, Clone)]
pub struct Plan {
    pub events: Vec<Event>,
    pub skipped: Vec<Skipped>,
    /// Indexed by [`Limb::index`].
    pub tracks: [Track; 3],
}

/// One limb's part of an event.
#[derive(Debug, Clone)]
struct LimbPlan {
    limb: Limb,
    prep: (f64, f64),
    prep_to: LimbPose,
    /// Stroke key poses with the time each is reached.
    keys: Vec<(f64, LimbPose)>,
    stroke: (f64, f64),
    hold_nominal_end: f64,
    hold_end: f64,
    retraction: Option<(f64, f64)>,
    /// The base a following beat keeps (see [`Candidate::base`]).
    base: LimbPose,
}

impl LimbPlan {
    fn held(&self) -> LimbPose {
        self.keys.last().map_or(self.prep_to, |k| k.1)
    }
}

/// One limb's share of a candidate: the limb, the pose preparation reaches, and the stroke keys
/// (pose, nominal duration at tempo 1).
type Part = (Limb, LimbPose, Vec<(LimbPose, f64)>);

/// A gesture to fit: start pose, stroke keys with durations, the main key.
struct Candidate {
    kind: Kind,
    word_index: usize,
    anchor: f64,
    word_end: f64,
    parts: Vec<Part>,
    main: usize,
    /// Beats keep their preparation slow (see [`OMEGA_SLOW`]).
    slow_prep: bool,
    /// The pose beats are performed around (ready, or the held gesture they continue).
    base: LimbPose,
    /// Which ways of following a pending gesture are allowed.
    follow: Follow,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Follow {
    /// Retract-and-rest or co-articulate, whichever fits (retraction preferred).
    Any,
    /// Only after a retraction and a rest (or from rest).
    FromRest,
    /// Only by co-articulating from the pending hold.
    Chain,
}

#[derive(Debug, Clone, Copy)]
enum Fit {
    /// The pending gesture retracts, the limb rests, then prepares from rest.
    Retract { prep_start: f64, retract: f64 },
    /// The pending gesture's hold runs into this preparation.
    Chain { prep_start: f64 },
    /// The limb is free (at rest).
    Free { prep_start: f64 },
}

impl Fit {
    fn prep_start(self) -> f64 {
        match self {
            Fit::Retract { prep_start, .. }
            | Fit::Chain { prep_start }
            | Fit::Free { prep_start } => prep_start,
        }
    }
}

struct Scheduler<'a> {
    style: &'a Style,
    /// Per limb: every plan in time order; the last may still be pending (hold end open).
    plans: [Vec<LimbPlan>; 3],
    /// Per limb: whether the last plan's hold end is still open.
    pending: [bool; 3],
}

/// Applies the rules to a take's words.
pub fn schedule<R: Rng>(words: &[Word], style: &Style, duration: f64, rng: &mut R) -> Plan {
    let dominant = match style.handedness {
        Handedness::Right => Limb::Right,
        Handedness::Left => Limb::Left,
    };
    let other = if dominant == Limb::Right {
        Limb::Left
    } else {
        Limb::Right
    };
    // Beat candidates are drawn for every stressed non-keyword word, in word order.
    let beat_drawn: Vec<bool> = words
        .iter()
        .map(|w| w.stressed && w.keyword.is_none() && rng.random_bool(style.beat_rate))
        .collect();
    let mut order: Vec<usize> = (0..words.len())
        .filter(|&i| words[i].keyword.is_some() || beat_drawn[i])
        .collect();
    order.sort_by(|&a, &b| words[a].stress.total_cmp(&words[b].stress));

    let mut s = Scheduler {
        style,
        plans: [Vec::new(), Vec::new(), Vec::new()],
        pending: [false; 3],
    };
    let mut events: Vec<(Event, Vec<(Limb, usize)>)> = Vec::new();
    let mut skipped = Vec::new();
    for (pos, &i) in order.iter().enumerate() {
        let w = &words[i];
        if let Some(g) = w.keyword {
            let shape = poses::shape(g);
            let mut tries: Vec<Vec<Limb>> = match shape.uses {
                Use::OneArm => vec![vec![dominant], vec![other]],
                Use::BothArms => vec![vec![dominant, other]],
                Use::Head => vec![vec![Limb::Head]],
                Use::All => vec![vec![dominant, other, Limb::Head]],
            };
            let placed = tries.drain(..).find_map(|limbs| {
                let c = s.keyword_candidate(i, w, g, &shape, &limbs);
                s.fit_all(&c).map(|fits| (c, fits))
            });
            match placed {
                Some((c, fits)) => events.push(s.commit(&c, &fits, w)),
                None => skipped.push(Skipped {
                    word_index: i,
                    word: w.text.clone(),
                    gesture: g,
                    reason: "no time to prepare after the previous gesture on its limbs",
                }),
            }
        } else {
            // From rest around the ready pose if there is time for it, otherwise as a beat on
            // top of the held gesture (keeping its base).
            let ready = dominant.side(&ARM_READY);
            let c = s.beat_candidate(i, w, dominant, ready, Follow::FromRest);
            let mut chosen = s.fit_all(&c).map(|f| (c, f));
            if chosen.is_none() {
                if let Some(base) = s.pending_base(dominant) {
                    let c = s.beat_candidate(i, w, dominant, base, Follow::Chain);
                    chosen = s.fit_all(&c).map(|f| (c, f));
                }
            }
            let Some((c, fits)) = chosen else { continue };
            // Look ahead: the next keyword that needs the dominant arm must still fit after it.
            let next_kw = order[pos + 1..].iter().find_map(|&j| {
                let g = words[j].keyword?;
                let shape = poses::shape(g);
                (shape.uses != Use::Head).then_some((j, g, shape))
            });
            if let Some((j, g, shape)) = next_kw {
                let limbs = match shape.uses {
                    Use::OneArm => vec![dominant],
                    Use::BothArms => vec![dominant, other],
                    _ => vec![dominant, other, Limb::Head],
                };
                let k = s.keyword_candidate(j, &words[j], g, &shape, &limbs);
                let beat_plan = s.limb_plan(&c, 0, fits[0]);
                if s.fit_after(&k, dominant, &beat_plan).is_none() {
                    continue;
                }
            }
            events.push(s.commit(&c, &fits, w));
        }
    }
    s.finish(duration);
    let events = events
        .into_iter()
        .map(|(mut e, refs)| {
            e.limb_phases = refs
                .iter()
                .map(|&(limb, k)| {
                    let p = &s.plans[limb.index()][k];
                    let phases = Phases {
                        preparation: p.prep,
                        stroke: p.stroke,
                        hold: (p.stroke.1, p.hold_end),
                        retraction: p.retraction,
                    };
                    (limb, phases)
                })
                .collect();
            if let Some((_, p)) = e.limb_phases.first() {
                e.phases = *p;
            }
            e
        })
        .collect();
    let tracks = [Limb::Right, Limb::Left, Limb::Head].map(|l| s.track(l));
    Plan {
        events,
        skipped,
        tracks,
    }
}

impl Scheduler<'_> {
    fn tempo(&self) -> f64 {
        self.style.tempo
    }

    fn prep_nominal(&self, c: &Candidate) -> f64 {
        match c.kind {
            Kind::Beat => BEAT_PREP_S * self.tempo(),
            Kind::Keyword(_) => PREP_S * self.tempo(),
        }
    }

    fn keyword_candidate(
        &self,
        i: usize,
        w: &Word,
        g: GestureKind,
        shape: &Shape,
        limbs: &[Limb],
    ) -> Candidate {
        let amp = self.style.amplitude;
        let parts = limbs
            .iter()
            .map(|&l| {
                let (pre, keys) = if l == Limb::Head {
                    (shape.head_pre, &shape.head_keys)
                } else {
                    (l.side(&shape.arm_pre), &shape.arm_keys)
                };
                let keys = keys
                    .iter()
                    .map(|(p, d)| {
                        let p = if l == Limb::Head { *p } else { l.side(p) };
                        (poses::scale(&pre, &p, amp), *d)
                    })
                    .collect();
                (l, pre, keys)
            })
            .collect();
        Candidate {
            kind: Kind::Keyword(g),
            word_index: i,
            anchor: w.stress,
            word_end: w.end,
            parts,
            main: shape.main,
            slow_prep: false,
            base: ARM_READY,
            follow: Follow::Any,
        }
    }

    /// The base pose of the limb's pending gesture, if one is pending.
    fn pending_base(&self, limb: Limb) -> Option<LimbPose> {
        let li = limb.index();
        self.pending[li]
            .then(|| self.plans[li].last().map(|p| p.base))
            .flatten()
    }

    fn beat_candidate(
        &self,
        i: usize,
        w: &Word,
        limb: Limb,
        base: LimbPose,
        follow: Follow,
    ) -> Candidate {
        let amp = self.style.amplitude;
        let up = poses::add(&base, &limb.side(&scale_offset(&BEAT_LIFT, amp)));
        let down = poses::add(&base, &limb.side(&scale_offset(&BEAT_DROP, amp)));
        Candidate {
            kind: Kind::Beat,
            word_index: i,
            anchor: w.stress,
            word_end: w.end,
            parts: vec![(limb, up, vec![(down, BEAT_STROKE_S)])],
            main: 0,
            slow_prep: true,
            base,
            follow,
        }
    }

    /// Stroke timing shared by all limbs of a candidate: per key the longest duration any limb
    /// needs, and the stroke start that puts the main key's midpoint on the anchor.
    fn stroke_times(&self, c: &Candidate) -> (f64, Vec<f64>) {
        let n = c.parts.iter().map(|p| p.2.len()).max().unwrap_or(0);
        let durs: Vec<f64> = (0..n)
            .map(|k| {
                c.parts
                    .iter()
                    .filter_map(|(_, pre, keys)| {
                        let from = if k == 0 { pre } else { &keys.get(k - 1)?.0 };
                        let (to, nominal) = keys.get(k)?;
                        Some(self.duration(from, to, nominal * self.tempo(), false))
                    })
                    .fold(0.0, f64::max)
            })
            .collect();
        let before: f64 = durs.iter().take(c.main).sum();
        let main = durs.get(c.main).copied().unwrap_or(0.0);
        (c.anchor - before - main / 2.0, durs)
    }

    /// A transition's duration: at least `nominal`, and slow enough that no joint exceeds
    /// [`OMEGA_MAX`] (and, for `slow`, that the joints together stay below [`OMEGA_SLOW`]).
    fn duration(&self, from: &LimbPose, to: &LimbPose, nominal: f64, slow: bool) -> f64 {
        let d = poses::joint_deltas(from, to);
        let max = d.iter().fold(0.0, |m: f64, v| m.max(*v));
        let sum: f64 = d.iter().sum();
        let mut t = nominal.max(PEAK_RATE * max / OMEGA_MAX);
        if slow {
            t = t.max(PEAK_RATE * sum / OMEGA_SLOW);
        }
        t
    }

    fn fit_all(&self, c: &Candidate) -> Option<Vec<Fit>> {
        c.parts
            .iter()
            .enumerate()
            .map(|(k, (limb, _, _))| {
                let last = self.plans[limb.index()].last();
                match last {
                    Some(p) if self.pending[limb.index()] => self.fit_after_part(c, k, p),
                    _ => self.fit_free(
                        c,
                        k,
                        last.map_or(0.0, |p| p.retraction.map_or(p.hold_end, |r| r.1)),
                    ),
                }
            })
            .collect()
    }

    /// Fits the candidate's part on `limb` after a hypothetical pending plan.
    fn fit_after(&self, c: &Candidate, limb: Limb, pending: &LimbPlan) -> Option<Fit> {
        let k = c.parts.iter().position(|p| p.0 == limb)?;
        self.fit_after_part(c, k, pending)
    }

    fn fit_free(&self, c: &Candidate, k: usize, free_since: f64) -> Option<Fit> {
        let (limb, pre, _) = &c.parts[k];
        let (stroke_start, _) = self.stroke_times(c);
        let tp = self.duration(&limb.rest(), pre, self.prep_nominal(c), c.slow_prep);
        let prep_start = stroke_start - tp;
        let earliest = if free_since > 0.0 {
            free_since + REST_MIN_S
        } else {
            0.0
        };
        (prep_start >= earliest).then_some(Fit::Free { prep_start })
    }

    fn fit_after_part(&self, c: &Candidate, k: usize, p: &LimbPlan) -> Option<Fit> {
        let (limb, pre, _) = &c.parts[k];
        let (stroke_start, _) = self.stroke_times(c);
        let rest = limb.rest();
        let held = p.held();
        let tr = self.duration(&held, &rest, RETRACT_S * self.tempo(), true);
        let tp_rest = self.duration(&rest, pre, self.prep_nominal(c), c.slow_prep);
        if c.follow != Follow::Chain
            && p.hold_nominal_end + tr + REST_MIN_S <= stroke_start - tp_rest
        {
            return Some(Fit::Retract {
                prep_start: stroke_start - tp_rest,
                retract: tr,
            });
        }
        if c.follow == Follow::FromRest {
            return None;
        }
        let tp = self.duration(&held, pre, self.prep_nominal(c), c.slow_prep);
        (p.stroke.1 + HOLD_MIN_S <= stroke_start - tp).then_some(Fit::Chain {
            prep_start: stroke_start - tp,
        })
    }

    fn limb_plan(&self, c: &Candidate, k: usize, fit: Fit) -> LimbPlan {
        let (limb, pre, keys) = &c.parts[k];
        let (stroke_start, durs) = self.stroke_times(c);
        let mut t = stroke_start;
        let keys: Vec<(f64, LimbPose)> = keys
            .iter()
            .zip(&durs)
            .map(|((p, _), d)| {
                t += d;
                (t, *p)
            })
            .collect();
        let hold = match c.kind {
            Kind::Beat => t + BEAT_HOLD_S * self.tempo(),
            Kind::Keyword(_) => {
                (t + KEYWORD_HOLD_S * self.tempo()).max(c.word_end + HOLD_AFTER_WORD_S)
            }
        };
        let base = match c.kind {
            Kind::Beat => c.base,
            Kind::Keyword(_) => keys.last().map_or(*pre, |k| k.1),
        };
        LimbPlan {
            limb: *limb,
            prep: (fit.prep_start(), stroke_start),
            prep_to: *pre,
            keys,
            stroke: (stroke_start, t),
            hold_nominal_end: hold,
            hold_end: hold,
            retraction: None,
            base,
        }
    }

    /// Closes the pending plans as the fits decided and records the new ones as pending.
    fn commit(&mut self, c: &Candidate, fits: &[Fit], w: &Word) -> (Event, Vec<(Limb, usize)>) {
        let mut refs = Vec::new();
        for (k, fit) in fits.iter().enumerate() {
            let plan = self.limb_plan(c, k, *fit);
            let li = plan.limb.index();
            if self.pending[li] {
                if let Some(prev) = self.plans[li].last_mut() {
                    match fit {
                        Fit::Retract { retract, .. } => {
                            prev.hold_end = prev.hold_nominal_end;
                            prev.retraction = Some((prev.hold_end, prev.hold_end + retract));
                        }
                        Fit::Chain { prep_start } => {
                            prev.hold_end = *prep_start;
                            prev.retraction = None;
                        }
                        Fit::Free { .. } => {}
                    }
                }
            }
            refs.push((plan.limb, self.plans[li].len()));
            self.plans[li].push(plan);
            self.pending[li] = true;
        }
        let event = Event {
            kind: c.kind,
            word_index: c.word_index,
            word: w.text.clone(),
            time: c.anchor,
            limbs: c.parts.iter().map(|p| p.0).collect(),
            phases: Phases {
                preparation: (0.0, 0.0),
                stroke: (0.0, 0.0),
                hold: (0.0, 0.0),
                retraction: None,
            },
            limb_phases: Vec::new(),
        };
        (event, refs)
    }

    /// Retracts every pending plan after its nominal hold, ending by `duration` when there is
    /// room for it.
    fn finish(&mut self, duration: f64) {
        for li in 0..3 {
            if !self.pending[li] {
                continue;
            }
            let tempo = self.tempo();
            let Some(prev) = self.plans[li].last() else {
                continue;
            };
            let rest = prev.limb.rest();
            let tr = self.duration(&prev.held(), &rest, RETRACT_S * tempo, true);
            if let Some(prev) = self.plans[li].last_mut() {
                let latest = (duration - tr).max(prev.stroke.1);
                prev.hold_end = prev.hold_nominal_end.min(latest);
                prev.retraction = Some((prev.hold_end, prev.hold_end + tr));
            }
            self.pending[li] = false;
        }
    }

    fn track(&self, limb: Limb) -> Track {
        let mut t = Track::new(limb.rest());
        for p in &self.plans[limb.index()] {
            t.push(p.prep.0, p.prep.1, p.prep_to);
            let mut start = p.stroke.0;
            for (end, pose) in &p.keys {
                t.push(start, *end, *pose);
                start = *end;
            }
            if let Some((a, b)) = p.retraction {
                t.push(a, b, limb.rest());
            }
        }
        t
    }
}

fn scale_offset(p: &LimbPose, k: f64) -> LimbPose {
    p.map(|j| j.map(|v| v * k))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn word(text: &str, start: f64, kw: Option<GestureKind>) -> Word {
        Word {
            text: text.into(),
            start,
            end: start + 0.3,
            stress: start + 0.12,
            stressed: true,
            syllables: 1,
            phonemes: String::new(),
            keyword: kw,
            sentence: 0,
        }
    }

    fn style() -> Style {
        Style {
            handedness: Handedness::Right,
            amplitude: 1.0,
            tempo: 1.0,
            beat_rate: 1.0,
            voice: "en-us".into(),
            speed: 160,
            pitch: 50,
            breath_hz: 0.25,
        }
    }

    #[test]
    fn keywords_get_their_gesture_with_the_stroke_on_the_word() {
        let words = vec![
            word("box", 1.5, None),
            word("you", 3.0, Some(GestureKind::PointForward)),
            word("no", 5.0, Some(GestureKind::HeadShake)),
            word("big", 7.0, Some(GestureKind::Spread)),
        ];
        let plan = schedule(&words, &style(), 10.0, &mut ChaCha8Rng::seed_from_u64(1));
        assert!(plan.skipped.is_empty(), "{:?}", plan.skipped);
        for e in plan
            .events
            .iter()
            .filter(|e| matches!(e.kind, Kind::Keyword(_)))
        {
            let w = &words[e.word_index];
            assert!(e.phases.stroke.0 < w.end && e.phases.stroke.1 > w.start);
            assert!(e.phases.preparation.1 == e.phases.stroke.0);
            assert!(e.phases.hold.1 >= w.end);
        }
        assert_eq!(plan.events.len(), 4);
        assert_eq!(plan.events[2].limbs, vec![Limb::Head]);
        assert_eq!(plan.events[3].limbs, vec![Limb::Right, Limb::Left]);
    }

    #[test]
    fn close_gestures_co_articulate_and_phases_do_not_overlap() {
        let words: Vec<Word> = (0..12)
            .map(|k| word("box", 1.5 + 0.6 * k as f64, None))
            .collect();
        let plan = schedule(&words, &style(), 12.0, &mut ChaCha8Rng::seed_from_u64(1));
        assert!(plan.events.len() >= 5, "{}", plan.events.len());
        assert!(plan.events.iter().any(|e| e.phases.retraction.is_none()));
        for pair in plan.events.windows(2) {
            assert!(pair[0].phases.end() <= pair[1].phases.start() + 1e-9);
        }
    }

    #[test]
    fn a_beat_never_blocks_a_keyword() {
        let words = vec![
            word("box", 1.2, None),
            word("I", 1.6, Some(GestureKind::PointSelf)),
        ];
        let plan = schedule(&words, &style(), 4.0, &mut ChaCha8Rng::seed_from_u64(1));
        assert!(plan.skipped.is_empty());
        assert!(plan
            .events
            .iter()
            .any(|e| e.kind == Kind::Keyword(GestureKind::PointSelf)));
    }
}
