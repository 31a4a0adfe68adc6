//! The BVH reader: one pass over the lines, hierarchy by recursive descent, frames line by line.

use std::path::Path;

use crate::motion::rotation::{Axis, Quat};
use crate::motion::skeleton::{Channel, Joint, Skeleton};
use crate::motion::{Motion, Pose};
use crate::{Error, Result};

/// Reads a BVH file. Returns the motion and the warnings (e.g. a `Frames:` line that disagrees
/// with the data lines, which is then ignored).
pub fn read(path: &Path) -> Result<(Motion, Vec<String>)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse(&String::from_utf8_lossy(&bytes), path)
}

/// Parses BVH text; `path` only names the source in errors.
pub fn parse(text: &str, path: &Path) -> Result<(Motion, Vec<String>)> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut warnings = Vec::new();
    let mut tokens = Tokens::new(text, path);
    let skeleton = parse_hierarchy(&mut tokens, &mut warnings)?;
    let mut lines = tokens.into_lines()?;
    let (declared, fps, header_line) = parse_motion_header(&mut lines, path)?;
    let frames = parse_frames(lines, &skeleton, declared, path)?;
    if frames.len() != declared {
        warnings.push(format!(
            "line {header_line}: `Frames: {declared}` but {} frame lines follow; using {}",
            frames.len(),
            frames.len()
        ));
    }
    Ok((
        Motion {
            skeleton,
            fps,
            frames,
        },
        warnings,
    ))
}

type Lines<'a> = std::iter::Map<
    std::iter::Enumerate<std::str::Lines<'a>>,
    fn((usize, &'a str)) -> (usize, &'a str),
>;

/// Whitespace-separated tokens with their 1-based line numbers.
struct Tokens<'a> {
    lines: Lines<'a>,
    path: &'a Path,
    line: usize,
    current: Vec<&'a str>,
    pos: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str, path: &'a Path) -> Self {
        let number: fn((usize, &'a str)) -> (usize, &'a str) = |(i, l)| (i + 1, l);
        Tokens {
            lines: text.lines().enumerate().map(number),
            path,
            line: 0,
            current: Vec::new(),
            pos: 0,
        }
    }

    fn next(&mut self) -> Option<&'a str> {
        while self.pos >= self.current.len() {
            let (n, l) = self.lines.next()?;
            self.line = n;
            self.current = l.split_whitespace().collect();
            self.pos = 0;
        }
        self.pos += 1;
        Some(self.current[self.pos - 1])
    }

    /// The tokens left on the current line.
    fn rest_of_line(&mut self) -> &[&'a str] {
        let start = self.pos.min(self.current.len());
        self.pos = self.current.len();
        &self.current[start..]
    }

    fn error(&self, message: impl Into<String>) -> Error {
        Error::parse(self.path, self.line.max(1), message)
    }

    fn expect_token(&mut self, what: &str) -> Result<&'a str> {
        self.next()
            .ok_or_else(|| self.error(format!("file ends where {what} was expected")))
    }

    fn expect(&mut self, keyword: &str) -> Result<()> {
        let t = self.expect_token(&format!("`{keyword}`"))?;
        if t.eq_ignore_ascii_case(keyword) {
            Ok(())
        } else {
            Err(self.error(format!("expected `{keyword}`, found `{t}`")))
        }
    }

    fn number(&mut self) -> Result<f64> {
        let t = self.expect_token("a number")?;
        parse_number(t).ok_or_else(|| self.error(format!("expected a number, found `{t}`")))
    }

    fn count(&mut self) -> Result<usize> {
        let t = self.expect_token("a channel count")?;
        t.parse::<usize>()
            .map_err(|_| self.error(format!("expected a channel count, found `{t}`")))
    }

    /// The remaining lines, once the hierarchy is read (`MOTION` must end its line).
    fn into_lines(mut self) -> Result<Lines<'a>> {
        if let Some(t) = self.rest_of_line().first() {
            let t = *t;
            return Err(self.error(format!("unexpected `{t}` after MOTION")));
        }
        Ok(self.lines)
    }
}

fn parse_number(t: &str) -> Option<f64> {
    t.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// Deeper nesting than any real rig, and shallow enough for the recursion's stack.
const MAX_DEPTH: usize = 256;

fn parse_hierarchy(tokens: &mut Tokens<'_>, warnings: &mut Vec<String>) -> Result<Skeleton> {
    tokens.expect("HIERARCHY")?;
    let mut skeleton = Skeleton::default();
    loop {
        let Some(t) = tokens.next() else {
            return Err(tokens.error("file ends before the MOTION section"));
        };
        if t.eq_ignore_ascii_case("ROOT") {
            parse_joint(tokens, &mut skeleton, None, 0, warnings)?;
        } else if t.eq_ignore_ascii_case("MOTION") {
            break;
        } else {
            return Err(tokens.error(format!("expected ROOT or MOTION, found `{t}`")));
        }
    }
    if skeleton.joints.is_empty() {
        return Err(tokens.error("the hierarchy has no joints"));
    }
    if skeleton.channel_count() == 0 {
        return Err(tokens.error("the hierarchy has no channels"));
    }
    Ok(skeleton)
}

/// Parses one joint after its `ROOT`/`JOINT` keyword, children included.
fn parse_joint(
    tokens: &mut Tokens<'_>,
    skeleton: &mut Skeleton,
    parent: Option<usize>,
    depth: usize,
    warnings: &mut Vec<String>,
) -> Result<()> {
    if depth > MAX_DEPTH {
        return Err(tokens.error(format!("joints nested deeper than {MAX_DEPTH}")));
    }
    let mut rest = tokens.rest_of_line().to_vec();
    let brace_on_line = rest.last() == Some(&"{");
    if brace_on_line {
        rest.pop();
    }
    if rest.is_empty() {
        return Err(tokens.error("joint without a name"));
    }
    let name = rest.join(" ");
    if !brace_on_line {
        tokens.expect("{")?;
    }
    let index = skeleton.joints.len();
    skeleton.joints.push(Joint {
        name: name.clone(),
        parent,
        offset: [0.0; 3],
        channels: Vec::new(),
        end_site: None,
    });
    let (mut has_offset, mut has_channels) = (false, false);
    loop {
        let Some(t) = tokens.next() else {
            return Err(tokens.error(format!("file ends inside joint `{name}` (missing `}}`)")));
        };
        if t == "}" {
            break;
        } else if t.eq_ignore_ascii_case("OFFSET") {
            if has_offset {
                return Err(tokens.error(format!("second OFFSET in joint `{name}`")));
            }
            skeleton.joints[index].offset = [tokens.number()?, tokens.number()?, tokens.number()?];
            has_offset = true;
        } else if t.eq_ignore_ascii_case("CHANNELS") {
            if has_channels {
                return Err(tokens.error(format!("second CHANNELS in joint `{name}`")));
            }
            skeleton.joints[index].channels = parse_channels(tokens)?;
            has_channels = true;
        } else if t.eq_ignore_ascii_case("JOINT") {
            parse_joint(tokens, skeleton, Some(index), depth + 1, warnings)?;
        } else if t.eq_ignore_ascii_case("End") {
            tokens.expect("Site")?;
            tokens.expect("{")?;
            tokens.expect("OFFSET")?;
            let offset = [tokens.number()?, tokens.number()?, tokens.number()?];
            tokens.expect("}")?;
            if skeleton.joints[index].end_site.is_some() {
                warnings.push(format!(
                    "line {}: joint `{name}` has a second End Site; kept the first",
                    tokens.line
                ));
            } else {
                skeleton.joints[index].end_site = Some(offset);
            }
        } else if t.eq_ignore_ascii_case("MOTION") {
            return Err(tokens.error(format!("MOTION inside joint `{name}` (missing `}}`)")));
        } else {
            return Err(tokens.error(format!("unexpected `{t}` in joint `{name}`")));
        }
    }
    if !has_offset {
        return Err(tokens.error(format!("joint `{name}` has no OFFSET")));
    }
    Ok(())
}

fn parse_channels(tokens: &mut Tokens<'_>) -> Result<Vec<Channel>> {
    let n = tokens.count()?;
    if n > 6 {
        return Err(tokens.error(format!("{n} channels; at most 6 are supported")));
    }
    let mut channels = Vec::with_capacity(n);
    for _ in 0..n {
        let t = tokens.expect_token("a channel name")?;
        let channel =
            parse_channel(t).ok_or_else(|| tokens.error(format!("unknown channel `{t}`")))?;
        if channels.contains(&channel) {
            return Err(tokens.error(format!("channel `{t}` listed twice")));
        }
        channels.push(channel);
    }
    let rotations = channels
        .iter()
        .filter(|c| matches!(c, Channel::Rotation(_)))
        .count();
    if rotations != 0 && rotations != 3 {
        return Err(tokens.error(format!(
            "{rotations} rotation channels; a joint needs 0 or 3"
        )));
    }
    Ok(channels)
}

fn parse_channel(t: &str) -> Option<Channel> {
    if t.len() != 9 {
        return None;
    }
    let axis = match t.as_bytes()[0].to_ascii_uppercase() {
        b'X' => Axis::X,
        b'Y' => Axis::Y,
        b'Z' => Axis::Z,
        _ => return None,
    };
    let kind = &t[1..];
    if kind.eq_ignore_ascii_case("position") {
        Some(Channel::Position(axis))
    } else if kind.eq_ignore_ascii_case("rotation") {
        Some(Channel::Rotation(axis))
    } else {
        None
    }
}

/// `Frames: N` and `Frame Time: T`; returns N, the frame rate and the `Frames:` line number.
fn parse_motion_header(lines: &mut Lines<'_>, path: &Path) -> Result<(usize, f64, usize)> {
    let (n_line, frames_text) = header_value(lines, path, "Frames")?;
    let declared = frames_text
        .parse::<usize>()
        .map_err(|_| Error::parse(path, n_line, format!("bad frame count `{frames_text}`")))?;
    let (t_line, time_text) = header_value(lines, path, "Frame Time")?;
    let frame_time = parse_number(time_text)
        .filter(|t| *t > 0.0 && (1.0 / t).is_finite())
        .ok_or_else(|| Error::parse(path, t_line, format!("bad frame time `{time_text}`")))?;
    Ok((declared, fps_from_frame_time(frame_time), n_line))
}

/// The value after `KEY:` on the next non-blank line.
fn header_value<'a>(lines: &mut Lines<'a>, path: &Path, key: &str) -> Result<(usize, &'a str)> {
    let mut last = 0;
    for (n, line) in lines.by_ref() {
        last = n;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let value = line
            .get(..key.len())
            .filter(|head| head.eq_ignore_ascii_case(key))
            .and_then(|_| line[key.len()..].trim_start().strip_prefix(':'))
            .ok_or_else(|| Error::parse(path, n, format!("expected `{key}:`, found `{line}`")))?;
        return Ok((n, value.trim()));
    }
    Err(Error::parse(
        path,
        last + 1,
        format!("file ends before `{key}:`"),
    ))
}

/// Frame times are usually written with 6 decimals (`0.008333`, `0.0666667`); a time within
/// 1e-6 s of an integer rate's is taken as that rate exactly.
pub fn fps_from_frame_time(frame_time: f64) -> f64 {
    let fps = 1.0 / frame_time;
    let rounded = fps.round();
    if rounded >= 1.0 && (frame_time - 1.0 / rounded).abs() < 1e-6 {
        rounded
    } else {
        fps
    }
}

fn parse_frames(
    lines: Lines<'_>,
    skeleton: &Skeleton,
    declared: usize,
    path: &Path,
) -> Result<Vec<Pose>> {
    let n_channels = skeleton.channel_count();
    let mut frames = Vec::with_capacity(declared.min(1 << 20));
    let mut values = Vec::with_capacity(n_channels);
    for (n, line) in lines {
        values.clear();
        for t in line.split_whitespace() {
            let v = parse_number(t)
                .ok_or_else(|| Error::parse(path, n, format!("expected a number, found `{t}`")))?;
            values.push(v);
        }
        if values.is_empty() {
            continue;
        }
        if values.len() != n_channels {
            return Err(Error::parse(
                path,
                n,
                format!(
                    "expected {n_channels} values, found {} (truncated or malformed frame)",
                    values.len()
                ),
            ));
        }
        frames.push(pose_from_values(skeleton, &values));
    }
    Ok(frames)
}

/// One frame's channel values (in file order) as local translations and rotations.
pub(crate) fn pose_from_values(skeleton: &Skeleton, values: &[f64]) -> Pose {
    let n = skeleton.joints.len();
    let mut pose = Pose {
        translations: Vec::with_capacity(n),
        rotations: Vec::with_capacity(n),
    };
    let mut at = 0;
    for joint in &skeleton.joints {
        let mut translation = joint.offset;
        let mut rotation = Quat::IDENTITY;
        for channel in &joint.channels {
            let v = values.get(at).copied().unwrap_or(0.0);
            at += 1;
            match channel {
                Channel::Position(axis) => translation[axis.index()] = v,
                Channel::Rotation(axis) => rotation = rotation * Quat::about(*axis, v),
            }
        }
        pose.translations.push(translation);
        pose.rotations.push(rotation);
    }
    pose
}
