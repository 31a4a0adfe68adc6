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
use super::poses::{
    self, LimbPose, Shape, Use, ARM_READY, ARM_REST, BEAT_BASE_SPREAD, BEAT_DROP, BEAT_LIFT,
    BEAT_REBOUND, KEYWORD_SPREAD,
};
use super::speech::Word;
use super::style::{Handedness, Style};
use super::track::{Track, PEAK_RATE};
use rand::Rng;

/// Every transition's per-joint peak rate (Euler L1, degrees per second): 4.75° a frame at 60 fps,
/// leaving room for the idle motion and head beats added on top.
pub const OMEGA_MAX: f64 = 285.0;
/// Beat preparations and all retractions keep the sum of their joints' peak rates below this, so
/// that a beat's stroke is the fastest thing in its span.
pub const OMEGA_SLOW: f64 = 450.0;
/// Nominal phase durations at tempo 1, seconds.
pub const PREP_S: f64 = 0.45;
pub const RETRACT_S: f64 = 0.55;
pub const BEAT_PREP_S: f64 = 0.20;
pub const BEAT_STROKE_S: f64 = 0.16;
pub const BEAT_REBOUND_S: f64 = 0.22;
/// A beat rebounds when the next gesture candidate's stress is at least this far (× tempo).
pub const REBOUND_GAP_S: f64 = 0.9;
pub const BEAT_HOLD_S: f64 = 0.10;
pub const KEYWORD_HOLD_S: f64 = 0.20;
/// A keyword's hold lasts at least until this long after its word ends.
pub const HOLD_AFTER_WORD_S: f64 = 0.10;
/// The shortest hold when co-articulating into the next gesture.
pub const HOLD_MIN_S: f64 = 0.08;
/// The shortest rest between a retraction and the next preparation: a limb only returns to rest
/// when it can stay there this long (long pauses); otherwise it flows into the next gesture.
pub const REST_MIN_S: f64 = 0.80;
/// When flowing from a hold into the next gesture, the preparation starts as soon as the hold's
/// nominal end, but lasts at most this long (× tempo); a longer gap is held.
pub const FLOW_MAX_S: f64 = 0.8;
/// Ranges of the per-instance amplitude factors: beats, and keyword gestures.
pub const BEAT_AMP: std::ops::Range<f64> = 0.7..1.3;
pub const KEYWORD_AMP: std::ops::Range<f64> = 0.85..1.15;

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
    /// A beat's base, which a following beat may keep (see [`Part::beat_base`]).
    beat_base: Option<LimbPose>,
}

impl LimbPlan {
    fn held(&self) -> LimbPose {
        self.keys.last().map_or(self.prep_to, |k| k.1)
    }
}

/// One limb's share of a candidate.
#[derive(Debug, Clone)]
struct Part {
    limb: Limb,
    /// The pose preparation reaches.
    pre: LimbPose,
    /// Stroke keys: pose and nominal duration at tempo 1.
    keys: Vec<(LimbPose, f64)>,
    /// A required part must fit for the gesture to happen; an optional one (the other arm
    /// following) joins only when it fits.
    required: bool,
    /// A beat's base pose (`None` for keyword gestures): a beat that cannot reach a fresh base
    /// in time beats again around it.
    beat_base: Option<LimbPose>,
    /// Which ways of following a pending gesture are allowed.
    follow: Follow,
}

/// A gesture to fit: its parts, stroke timing anchor and main key.
struct Candidate {
    kind: Kind,
    word_index: usize,
    anchor: f64,
    word_end: f64,
    parts: Vec<Part>,
    main: usize,
    /// Beats keep their preparation slow (see [`OMEGA_SLOW`]).
    slow_prep: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Follow {
    /// Retract-and-rest or co-articulate, whichever fits (rest preferred).
    Any,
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

/// Per-word draws that make every gesture instance different: per arm (right, left; right-arm
/// frame) a beat base offset and amplitude factor and a keyword offset, and a keyword amplitude
/// factor. Drawn for every word in word order, used or not.
#[derive(Debug, Clone)]
struct Variation {
    beat_base: [LimbPose; 2],
    beat_amp: [f64; 2],
    keyword_offset: [LimbPose; 2],
    keyword_amp: f64,
}

impl Variation {
    fn draw<R: Rng>(rng: &mut R) -> Variation {
        fn offset<R: Rng>(spread: &LimbPose, rng: &mut R) -> LimbPose {
            spread.map(|j| j.map(|half| rng.random_range(-1.0..1.0) * half))
        }
        let arm = |rng: &mut R| {
            let base = offset(&BEAT_BASE_SPREAD, rng);
            let amp = rng.random_range(BEAT_AMP);
            let kw = offset(&KEYWORD_SPREAD, rng);
            (base, amp, kw)
        };
        let (rb, ra, rk) = arm(rng);
        let (lb, la, lk) = arm(rng);
        Variation {
            beat_base: [rb, lb],
            beat_amp: [ra, la],
            keyword_offset: [rk, lk],
            keyword_amp: rng.random_range(KEYWORD_AMP),
        }
    }
}

struct Scheduler<'a> {
    style: &'a Style,
    dominant: Limb,
    other: Limb,
    /// Per limb: every plan in time order; the last may still be pending (hold end open).
    plans: [Vec<LimbPlan>; 3],
    /// Per limb: whether the last plan's hold end is still open.
    pending: [bool; 3],
}

/// What the scheduler reads while placing candidates.
struct Context<'w> {
    words: &'w [Word],
    vars: Vec<Variation>,
    /// Candidate word indices in stress-time order.
    order: Vec<usize>,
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
    let vars: Vec<Variation> = words.iter().map(|_| Variation::draw(rng)).collect();
    let mut order: Vec<usize> = (0..words.len())
        .filter(|&i| words[i].keyword.is_some() || beat_drawn[i])
        .collect();
    order.sort_by(|&a, &b| words[a].stress.total_cmp(&words[b].stress));
    let cx = Context { words, vars, order };

    let mut s = Scheduler {
        style,
        dominant,
        other,
        plans: [Vec::new(), Vec::new(), Vec::new()],
        pending: [false; 3],
    };
    let mut events: Vec<(Event, Vec<(Limb, usize)>)> = Vec::new();
    let mut skipped = Vec::new();
    for (pos, &i) in cx.order.iter().enumerate() {
        let w = &words[i];
        if let Some(g) = w.keyword {
            match s.place_keyword(&cx, pos, g) {
                Some(event) => events.push(event),
                None => skipped.push(Skipped {
                    word_index: i,
                    word: w.text.clone(),
                    gesture: g,
                    reason: "no time to prepare after the previous gesture on its limbs",
                }),
            }
        } else if let Some(event) = s.place_beat(&cx, pos) {
            events.push(event);
        }
    }
    s.finish(duration);
    let events = events
        .into_iter()
        .map(|(e, refs)| s.with_phases(e, &refs))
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

    fn arm_index(limb: Limb) -> usize {
        usize::from(limb == Limb::Left)
    }

    fn prep_nominal(&self, c: &Candidate) -> f64 {
        match c.kind {
            Kind::Beat => BEAT_PREP_S * self.tempo(),
            Kind::Keyword(_) => PREP_S * self.tempo(),
        }
    }

    /// Fills in every limb's phases from the final plans.
    fn with_phases(&self, mut e: Event, refs: &[(Limb, usize)]) -> Event {
        e.limb_phases = refs
            .iter()
            .map(|&(limb, k)| {
                let p = &self.plans[limb.index()][k];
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
    }

    /// The limbs a keyword gesture tries, in order of preference.
    fn keyword_tries(&self, uses: Use) -> Vec<Vec<Limb>> {
        let (d, o) = (self.dominant, self.other);
        match uses {
            Use::OneArm => vec![vec![d], vec![o]],
            Use::BothArms => vec![vec![d, o]],
            Use::Head => vec![vec![Limb::Head]],
            Use::All => vec![vec![d, o, Limb::Head]],
        }
    }

    /// Places word `cx.order[pos]`'s keyword gesture `g` on the first limbs it fits; the other
    /// arm joins a one-armed gesture when it can without blocking the next keyword.
    fn place_keyword(
        &mut self,
        cx: &Context<'_>,
        pos: usize,
        g: GestureKind,
    ) -> Option<(Event, Vec<(Limb, usize)>)> {
        let i = cx.order[pos];
        let shape = poses::shape(g);
        let (c, mut fits) = self
            .keyword_tries(shape.uses)
            .into_iter()
            .find_map(|limbs| {
                let c = self.keyword_candidate(cx, i, g, &shape, &limbs, true);
                self.fit_all(&c).map(|fits| (c, fits))
            })?;
        self.drop_blocking_parts(cx, pos, &c, &mut fits, false)?;
        Some(self.commit(&c, &fits, &cx.words[i]))
    }

    /// Places a beat on word `cx.order[pos]`: around a fresh base if it fits, otherwise around
    /// the base of the dominant arm's pending beat; dropped when it fits neither or would block
    /// the next keyword gesture of the dominant arm.
    fn place_beat(&mut self, cx: &Context<'_>, pos: usize) -> Option<(Event, Vec<(Limb, usize)>)> {
        let i = cx.order[pos];
        // A beat rebounds only when the next candidate is far enough away for it.
        let rebound = cx.order.get(pos + 1).is_none_or(|&j| {
            cx.words[j].stress - cx.words[i].stress >= REBOUND_GAP_S * self.tempo()
        });
        let c = self.beat_candidate(cx, i, None, rebound);
        let mut chosen = self.fit_all(&c).map(|f| (c, f));
        if chosen.is_none() {
            if let Some(base) = self.pending_base(self.dominant) {
                let c = self.beat_candidate(cx, i, Some(base), rebound);
                chosen = self.fit_all(&c).map(|f| (c, f));
            }
        }
        let (c, mut fits) = chosen?;
        self.drop_blocking_parts(cx, pos, &c, &mut fits, true)?;
        Some(self.commit(&c, &fits, &cx.words[i]))
    }

    /// Beats never block keywords: drops every arm part (optional parts always, required ones
    /// when `required_too`) after which the next keyword gesture that needs that arm would no
    /// longer fit. `None` when a required part had to go.
    fn drop_blocking_parts(
        &self,
        cx: &Context<'_>,
        pos: usize,
        c: &Candidate,
        fits: &mut [Option<Fit>],
        required_too: bool,
    ) -> Option<()> {
        for (k, part) in c.parts.iter().enumerate() {
            let Some(fit) = fits[k] else { continue };
            if part.limb == Limb::Head || (part.required && !required_too) {
                continue;
            }
            let plan = self.limb_plan(c, k, fit);
            if !self.next_keyword_fits(cx, pos, part.limb, &plan) {
                if part.required {
                    return None;
                }
                fits[k] = None;
            }
        }
        Some(())
    }

    /// Whether the next keyword gesture (after `cx.order[pos]`) that needs `limb` still fits
    /// after `plan` on it. A one-armed gesture needs the dominant arm.
    fn next_keyword_fits(&self, cx: &Context<'_>, pos: usize, limb: Limb, plan: &LimbPlan) -> bool {
        let next = cx.order[pos + 1..].iter().find_map(|&j| {
            let g = cx.words[j].keyword?;
            let shape = poses::shape(g);
            let limbs = self.keyword_tries(shape.uses).into_iter().next()?;
            limbs.contains(&limb).then_some((j, g, shape, limbs))
        });
        let Some((j, g, shape, limbs)) = next else {
            return true;
        };
        let k = self.keyword_candidate(cx, j, g, &shape, &limbs, false);
        self.fit_after(&k, limb, plan).is_some()
    }

    fn keyword_candidate(
        &self,
        cx: &Context<'_>,
        i: usize,
        g: GestureKind,
        shape: &Shape,
        limbs: &[Limb],
        companion: bool,
    ) -> Candidate {
        let (w, var) = (&cx.words[i], &cx.vars[i]);
        let amp = self.style.amplitude * var.keyword_amp;
        let mut parts: Vec<Part> = limbs
            .iter()
            .map(|&l| {
                let (pre, keys) = if l == Limb::Head {
                    (shape.head_pre, shape.head_keys.clone())
                } else {
                    let off = &var.keyword_offset[Self::arm_index(l)];
                    let place = |p: &LimbPose| l.side(&poses::add(p, off));
                    let pre = place(&shape.arm_pre);
                    let keys = shape.arm_keys.iter().map(|(p, d)| (place(p), *d)).collect();
                    (pre, keys)
                };
                let keys: Vec<(LimbPose, f64)> = keys
                    .iter()
                    .map(|(p, d)| (poses::scale(&pre, p, amp), *d))
                    .collect();
                Part {
                    limb: l,
                    pre,
                    keys,
                    required: true,
                    beat_base: None,
                    follow: Follow::Any,
                }
            })
            .collect();
        if companion && shape.uses == Use::OneArm {
            let o = if limbs.contains(&self.dominant) {
                self.other
            } else {
                self.dominant
            };
            let mut part = self.beat_part(var, o, None, self.style.follow, false);
            // The gesture has one stroke key: the following arm strikes without a rebound.
            part.keys.truncate(shape.arm_keys.len());
            parts.push(part);
        }
        Candidate {
            kind: Kind::Keyword(g),
            word_index: i,
            anchor: w.stress,
            word_end: w.end,
            parts,
            main: shape.main,
            slow_prep: false,
        }
    }

    /// The base pose of the limb's pending gesture, if one is pending and is a beat.
    fn pending_base(&self, limb: Limb) -> Option<LimbPose> {
        let li = limb.index();
        self.pending[li]
            .then(|| self.plans[li].last().and_then(|p| p.beat_base))
            .flatten()
    }

    /// One arm's beat: lift, strike and rebound around `base` (or the ready pose moved by the
    /// word's drawn offset), `share` of the style's amplitude times the word's factor.
    fn beat_part(
        &self,
        var: &Variation,
        limb: Limb,
        base: Option<LimbPose>,
        share: f64,
        required: bool,
    ) -> Part {
        let a = Self::arm_index(limb);
        let follow = if base.is_some() {
            Follow::Chain
        } else {
            Follow::Any
        };
        let base = base.unwrap_or_else(|| limb.side(&poses::add(&ARM_READY, &var.beat_base[a])));
        let amp = self.style.amplitude * share * var.beat_amp[a];
        let up = poses::add(&base, &limb.side(&scale_offset(&BEAT_LIFT, amp)));
        let down = poses::add(&base, &limb.side(&scale_offset(&BEAT_DROP, amp)));
        let rebound = poses::add(
            &base,
            &limb.side(&scale_offset(&BEAT_LIFT, amp * BEAT_REBOUND)),
        );
        Part {
            limb,
            pre: up,
            keys: vec![(down, BEAT_STROKE_S), (rebound, BEAT_REBOUND_S)],
            required,
            beat_base: Some(base),
            follow,
        }
    }

    /// A beat on the dominant arm (around `held`, the pending gesture's base, when given; else
    /// around a fresh base), with the other arm following at the style's `follow` share.
    fn beat_candidate(
        &self,
        cx: &Context<'_>,
        i: usize,
        held: Option<LimbPose>,
        rebound: bool,
    ) -> Candidate {
        let (w, var) = (&cx.words[i], &cx.vars[i]);
        let mut parts = vec![
            self.beat_part(var, self.dominant, held, 1.0, true),
            self.beat_part(var, self.other, None, self.style.follow, false),
        ];
        if !rebound {
            for p in &mut parts {
                p.keys.truncate(1);
            }
        }
        Candidate {
            kind: Kind::Beat,
            word_index: i,
            anchor: w.stress,
            word_end: w.end,
            parts,
            main: 0,
            slow_prep: true,
        }
    }

    /// The duration a part needs for its stroke key `k`.
    fn key_duration(&self, part: &Part, k: usize) -> Option<f64> {
        let from = if k == 0 {
            &part.pre
        } else {
            &part.keys.get(k - 1)?.0
        };
        let (to, nominal) = part.keys.get(k)?;
        Some(self.duration(from, to, nominal * self.tempo(), false))
    }

    /// Stroke timing shared by all limbs of a candidate: per key the longest duration any
    /// required limb needs, and the stroke start that puts the main key's midpoint on the anchor.
    fn stroke_times(&self, c: &Candidate) -> (f64, Vec<f64>) {
        let required = || c.parts.iter().filter(|p| p.required);
        let n = required().map(|p| p.keys.len()).max().unwrap_or(0);
        let durs: Vec<f64> = (0..n)
            .map(|k| {
                required()
                    .filter_map(|p| self.key_duration(p, k))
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

    /// Per part its fit (`None` for an optional part that does not fit); `None` when a
    /// required part does not fit.
    fn fit_all(&self, c: &Candidate) -> Option<Vec<Option<Fit>>> {
        let (_, durs) = self.stroke_times(c);
        c.parts
            .iter()
            .enumerate()
            .map(|(k, part)| {
                let keys_fit = (0..part.keys.len()).all(|n| {
                    self.key_duration(part, n)
                        .zip(durs.get(n))
                        .is_some_and(|(need, have)| need <= have + 1e-9)
                });
                let last = self.plans[part.limb.index()].last();
                let fit = match last {
                    _ if !keys_fit => None,
                    Some(p) if self.pending[part.limb.index()] => self.fit_after_part(c, k, p),
                    _ => self.fit_free(c, k),
                };
                match fit {
                    None if part.required => None,
                    f => Some(f),
                }
            })
            .collect()
    }

    /// Fits the candidate's required part on `limb` after a hypothetical pending plan.
    fn fit_after(&self, c: &Candidate, limb: Limb, pending: &LimbPlan) -> Option<Fit> {
        let k = c.parts.iter().position(|p| p.limb == limb && p.required)?;
        self.fit_after_part(c, k, pending)
    }

    /// A limb that has never gestured prepares from rest, not before the take's start.
    fn fit_free(&self, c: &Candidate, k: usize) -> Option<Fit> {
        let part = &c.parts[k];
        let (stroke_start, _) = self.stroke_times(c);
        let tp = self.duration(
            &part.limb.rest(),
            &part.pre,
            self.prep_nominal(c),
            c.slow_prep,
        );
        let prep_start = stroke_start - tp;
        (prep_start >= 0.0).then_some(Fit::Free { prep_start })
    }

    fn fit_after_part(&self, c: &Candidate, k: usize, p: &LimbPlan) -> Option<Fit> {
        let part = &c.parts[k];
        let (stroke_start, _) = self.stroke_times(c);
        let rest = part.limb.rest();
        let held = p.held();
        let tr = self.duration(&held, &rest, RETRACT_S * self.tempo(), true);
        let tp_rest = self.duration(&rest, &part.pre, self.prep_nominal(c), c.slow_prep);
        if part.follow != Follow::Chain
            && p.hold_nominal_end + tr + REST_MIN_S * self.tempo() <= stroke_start - tp_rest
        {
            return Some(Fit::Retract {
                prep_start: stroke_start - tp_rest,
                retract: tr,
            });
        }
        // Co-articulation: flow from the hold's nominal end, within FLOW_MAX_S.
        let needed = self.duration(&held, &part.pre, self.prep_nominal(c), c.slow_prep);
        let flow = (stroke_start - p.hold_nominal_end).min(FLOW_MAX_S * self.tempo());
        let prep_start = stroke_start - needed.max(flow);
        (p.stroke.1 + HOLD_MIN_S <= prep_start).then_some(Fit::Chain { prep_start })
    }

    fn limb_plan(&self, c: &Candidate, k: usize, fit: Fit) -> LimbPlan {
        let part = &c.parts[k];
        let (stroke_start, durs) = self.stroke_times(c);
        let mut t = stroke_start;
        let keys: Vec<(f64, LimbPose)> = part
            .keys
            .iter()
            .zip(&durs)
            .map(|((p, _), d)| {
                t += d;
                (t, *p)
            })
            .collect();
        // Every limb of a gesture ends its stroke with the gesture's.
        let t = stroke_start + durs.iter().sum::<f64>();
        let hold = match c.kind {
            Kind::Beat => t + BEAT_HOLD_S * self.tempo(),
            Kind::Keyword(_) => {
                (t + KEYWORD_HOLD_S * self.tempo()).max(c.word_end + HOLD_AFTER_WORD_S)
            }
        };
        LimbPlan {
            limb: part.limb,
            prep: (fit.prep_start(), stroke_start),
            prep_to: part.pre,
            keys,
            stroke: (stroke_start, t),
            hold_nominal_end: hold,
            hold_end: hold,
            retraction: None,
            beat_base: part.beat_base,
        }
    }

    /// Closes the pending plans as the fits decided and records the new ones as pending; parts
    /// without a fit are left out.
    fn commit(
        &mut self,
        c: &Candidate,
        fits: &[Option<Fit>],
        w: &Word,
    ) -> (Event, Vec<(Limb, usize)>) {
        let mut refs = Vec::new();
        for (k, fit) in fits.iter().enumerate() {
            let Some(fit) = fit else { continue };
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
            limbs: refs.iter().map(|r| r.0).collect(),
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
            follow: 0.7,
            drift: 1.0,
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
    fn beats_are_two_handed_and_rest_only_on_long_pauses() {
        // Beats every 0.9 s, a 4 s pause, then beats again.
        let mut words: Vec<Word> = (0..6)
            .map(|k| word("box", 1.5 + 0.9 * k as f64, None))
            .collect();
        words.extend((0..6).map(|k| word("box", 10.0 + 0.9 * k as f64, None)));
        let plan = schedule(&words, &style(), 16.0, &mut ChaCha8Rng::seed_from_u64(1));
        let beats: Vec<&Event> = plan
            .events
            .iter()
            .filter(|e| e.kind == Kind::Beat)
            .collect();
        assert!(beats.len() >= 8, "{}", beats.len());
        assert!(beats.iter().all(|e| e.limbs[0] == Limb::Right));
        let two = beats
            .iter()
            .filter(|e| e.limbs == [Limb::Right, Limb::Left])
            .count();
        assert!(two * 10 >= beats.len() * 6, "{two} of {}", beats.len());
        // Within a run the dominant arm flows on; it retracts only before the pause and at the end.
        let retracting: Vec<f64> = beats
            .iter()
            .filter(|e| e.phases.retraction.is_some())
            .map(|e| e.time)
            .collect();
        assert!(
            !retracting.is_empty() && retracting.len() <= 2,
            "{retracting:?}"
        );
        assert!(retracting.iter().all(|&t| t > 5.0), "{retracting:?}");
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
