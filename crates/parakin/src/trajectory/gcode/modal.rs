//! The interpreter, block by block: the modal state, settings, modal and non-modal codes, and
//! the motion of each block (G-code reference: "Order of Execution", "Modal Groups").

use crate::error::GcodeError;
#[allow(unused_imports)]
use crate::prelude::*;

use super::lex::Block;
use super::moves::Source;
use super::*;

impl<'a> Segments<'a> {
    /// The reader of `src` with `options`.
    pub fn new(src: &'a str, options: GcodeOptions) -> Result<Self> {
        options.limits.validate()?;
        if !(options.scale.is_finite() && options.scale > 0.0) {
            return Err(Error::Gcode(GcodeError::Scale { scale: options.scale }));
        }
        if !options
            .origin
            .iter()
            .chain(options.start.iter())
            .chain(options.home.iter())
            .all(|v| v.is_finite())
        {
            return Err(Error::Gcode(GcodeError::NonFinitePlacement));
        }
        Ok(Self {
            lines: src.lines().enumerate(),
            opt: options,
            units: 1e-3,
            absolute: true,
            arc_absolute: false,
            motion: None,
            plane: 17,
            projected: [false; 2],
            long_dwells: None,
            feed: None,
            coord: 0,
            offsets: [Vector2::zeros(); 9],
            g92: Vector2::zeros(),
            g92_saved: Vector2::zeros(),
            pos: Vector2::zeros(),
            psi: options.start.z,
            tolerance: None,
            naive: None,
            tracked: [None; 6],
            ignored: Vec::new(),
            capped: None,
            notes: Vec::new(),
            queue: std::collections::VecDeque::new(),
            run: None,
            started: false,
            ended: false,
            at: options.start.xy(),
            at_psi: options.start.z,
        })
    }

    /// The robot-frame point of machine position `p`.
    pub(super) fn place(&self, p: &Vector2<Real>) -> Vector2<Real> {
        self.opt.origin + p * self.opt.scale
    }

    pub(super) fn offset(&self) -> Vector2<Real> {
        self.offsets[self.coord] + self.g92
    }

    /// The summary warnings: one per ignored code and per tracked axis, and the capped feed.
    #[must_use]
    pub fn summary(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (k, t) in self.tracked.iter().enumerate() {
            if let Some(t) = t {
                let blocks = format!("{} block{}", t.blocks, if t.blocks == 1 { "" } else { "s" });
                let units = if linear(k) { "mm" } else { "program units" };
                out.push(if t.lo == t.hi {
                    // given but never moved (a `Z0` on every line): no range to speak of
                    format!(
                        "{} given in {blocks} (first at line {}), always {} {units}: not an axis of the planar robot",
                        OTHER_AXES[k],
                        t.first,
                        fmt_num(t.lo)
                    )
                } else {
                    format!(
                        "{} moved in {blocks} (first at line {}, from {} to {} {units}): not an axis of the planar robot, its moves take no time here",
                        OTHER_AXES[k],
                        t.first,
                        fmt_num(t.lo),
                        fmt_num(t.hi)
                    )
                });
            }
        }
        for i in &self.ignored {
            out.push(format!(
                "{} ({}) in {} block{}, first at line {}: ignored",
                i.code,
                i.what,
                i.count,
                if i.count == 1 { "" } else { "s" },
                i.first
            ));
        }
        if let Some((line, p, n, total)) = self.long_dwells {
            out.push(format!(
                "G4 P of {} s or more in {n} block{}, first at line {line} (P{}), {} s of dwells in all: P is seconds here, as in LinuxCNC and Fanuc; a program for Marlin or a plotter means milliseconds (P{} would be {} s)",
                fmt_num(LONG_DWELL),
                if n == 1 { "" } else { "s" },
                fmt_num(p),
                fmt_num(total),
                fmt_num(p),
                fmt_num(p / 1000.0)
            ));
        }
        if let Some((line, f, n)) = self.capped {
            out.push(format!(
                "line {line}: F is {} m/s, above the speed limit {} m/s: capped to it ({n} block{} in all)",
                fmt_num(f),
                fmt_num(self.opt.limits.speed),
                if n == 1 { "" } else { "s" }
            ));
        }
        out
    }

    pub(super) fn ignore(&mut self, code: String, what: &'static str, line: usize) {
        match self.ignored.iter_mut().find(|i| i.code == code) {
            Some(i) => i.count += 1,
            None => self.ignored.push(Ignored { code, what, count: 1, first: line }),
        }
    }

    /// The next segment or error.
    pub(super) fn next_item(&mut self) -> Option<core::result::Result<SegmentSpec, RefusedLine>> {
        loop {
            if let Some(s) = self.queue.pop_front() {
                return Some(Ok(s));
            }
            if self.ended {
                return None;
            }
            let Some((i, text)) = self.lines.next() else {
                self.ended = true;
                self.flush_run();
                continue;
            };
            let line = i + 1;
            if let Err(message) = self.block(text, line) {
                return Some(Err(RefusedLine { line, message }));
            }
        }
    }

    /// Interprets one block, in LinuxCNC's order of execution (overview, "G-code Order of
    /// Execution").
    /// One block (line), in the order of RS274/NGC's execution (g-code.html#gcode:order): the
    /// words read and checked, the settings and machine codes (2–10), the modal codes (11–19),
    /// the non-modal group (20), the motion (21), then the stops.
    pub(super) fn block(&mut self, text: &str, line: usize) -> core::result::Result<(), String> {
        let Some(b) = Block::read(text)? else {
            return Ok(());
        };
        let stop_after = self.settings(&b, line)?;
        Self::one_motion_code(&b)?;
        let non_modal = self.modal_codes(&b, line)?;
        self.words_used(&b)?;
        if let Some(code) = non_modal
            && self.non_modal(&b, code, line)?
        {
            return self.finish_block(stop_after, line);
        }
        self.motion_of(&b, line)?;
        self.track_axes(&|c| b.get(c), line);
        self.finish_block(stop_after, line)
    }

    /// Two of G0, G1, G2 and G3 in one block are an error, as in LinuxCNC: which one moves would
    /// be a guess. (G80 beside one of them is taken, as Fanuc-style programs write `G80 G00` on a
    /// safety line: it cancels canned cycles, which are not followed here, and the motion holds.)
    /// Two different codes of another modal group followed here (plane, distance, arc
    /// distance, units, coordinate system, path control, tool length, canned-cycle return) are
    /// refused the same way, where the block would otherwise take the last: `G17 G18` is a
    /// program error, not a choice (LinuxCNC refuses both; the same code twice says one thing
    /// and is taken).
    pub(super) fn one_motion_code(b: &Block<'_>) -> core::result::Result<(), String> {
        let mut motion = b.gs.iter().filter(|g| matches!((g.0, g.1), (0..=3, 0)));
        if let (Some(first), Some(second)) = (motion.next(), motion.next()) {
            return Err(format!(
                "`{} {}`: two motion codes (G0, G1, G2, G3) in one block",
                first.2, second.2
            ));
        }
        // (name, codes as (G, minor)) of LinuxCNC's modal groups 2, 3, 4, 6, 8, 10, 12, 13
        let group = |g: u32, minor: u32| -> Option<(&'static str, &'static str)> {
            Some(match (g, minor) {
                (17..=19, 0) => ("plane", "G17, G18, G19"),
                (90 | 91, 0) => ("distance", "G90, G91"),
                (90 | 91, 1) => ("arc distance", "G90.1, G91.1"),
                (20 | 21, 0) => ("units", "G20, G21"),
                (43, _) | (49, 0) => ("tool length offset", "G43, G49"),
                (98 | 99, 0) => ("canned-cycle return", "G98, G99"),
                (54..=58, 0) | (59, 0..=3) => ("coordinate system", "G54 to G59.3"),
                (61, 0 | 1) | (64, 0) => ("path control", "G61, G61.1, G64"),
                _ => return None,
            })
        };
        for (i, &(g, minor, t)) in b.gs.iter().enumerate() {
            let Some(this) = group(g, minor) else { continue };
            if let Some(&(_, _, other)) =
                b.gs.iter().skip(i + 1).find(|x| group(x.0, x.1) == Some(this) && (x.0, x.1) != (g, minor))
            {
                return Err(format!(
                    "`{t} {other}`: two codes of the {} group ({}) in one block",
                    this.0, this.1
                ));
            }
        }
        Ok(())
    }

    /// P, Q and L must belong to a command of the block (after its modal codes are read): a word
    /// no command uses would change nothing here while the program means something by it (an
    /// arc's P is its number of turns in LinuxCNC).
    pub(super) fn words_used(&self, b: &Block<'_>) -> core::result::Result<(), String> {
        let g = |code: u32| b.gs.iter().any(|x| x.0 == code && x.1 == 0);
        // the M codes followed as warnings (all but the stops and ends) take their words with them
        // (M62–M68's P and Q, a user M code's, a printer's M73 P progress): ignored alike
        let m_words = b.ms.iter().any(|&(m, _)| !matches!(m, 0 | 1 | 2 | 30));
        let moves =
            "XYC".chars().any(|c| b.get(c).is_some()) || ['I', 'J', 'R'].iter().any(|&c| b.get(c).is_some());
        let arc =
            moves && matches!(self.motion, Some(2 | 3)) && !g(4) && !g(10) && !g(28) && !g(30) && !g(92);
        if let Some(p) = b.get('P') {
            if arc {
                // one turn is the arc as written; more go round the circle again first (LinuxCNC's
                // full turns): a whole number, in the XY plane
                if !(p >= 1.0 && p.fract() == 0.0) {
                    return Err(format!(
                        "`{}`: an arc's turns P must be a whole number of at least 1, got {p}",
                        b.text_of('P')
                    ));
                }
                if p != 1.0 && self.plane != 17 {
                    return Err(format!(
                        "`{}`: an arc of {p} turns in the {} plane cannot be followed (its projection): give each turn as an arc of its own",
                        b.text_of('P'),
                        if self.plane == 18 { "XZ" } else { "YZ" }
                    ));
                }
            } else if !(g(4) || g(10) || g(64) || m_words) {
                return Err(format!(
                    "`{}`: no command of this block takes P (G4's dwell, G10, G64's tolerance, an arc's turns)",
                    b.text_of('P')
                ));
            }
        }
        if b.get('Q').is_some() && !(g(64) || m_words) {
            return Err(format!(
                "`{}`: no command of this block takes Q (G64's naive-CAM tolerance)",
                b.text_of('Q')
            ));
        }
        if b.get('L').is_some() && !(g(10) || m_words) {
            return Err(format!("`{}`: no command of this block takes L (G10)", b.text_of('L')));
        }
        Ok(())
    }

    /// F, S, T, H, D and the M codes; the program stop or end the block asks for.
    pub(super) fn settings(
        &mut self,
        b: &Block<'_>,
        line: usize,
    ) -> core::result::Result<Option<u32>, String> {
        // 2–10: feed mode, F, S, T, M6, spindle, coolant, overrides (m-code.html, g-code.html)
        if let Some(f) = b.get('F') {
            if !(f > 0.0) {
                return Err(format!("`{}`: the feed must be positive", b.text_of('F')));
            }
            let speed = f * self.units / 60.0; // units per minute (G94)
            if speed > self.opt.limits.speed {
                self.capped = Some(match self.capped {
                    None => (line, speed, 1),
                    Some((l, s, n)) => (l, s, n + 1),
                });
            }
            self.feed = Some(speed.min(self.opt.limits.speed));
        }
        if b.get('S').is_some() {
            self.ignore("S".into(), "spindle speed", line);
        }
        if b.get('T').is_some() {
            self.ignore("T".into(), "tool select", line);
        }
        if b.get('H').is_some() && !b.gs.iter().any(|g| g.0 == 43) {
            self.ignore("H".into(), "tool length offset number", line);
        }
        if b.get('D').is_some() {
            self.ignore("D".into(), "cutter radius number", line);
        }
        let mut stop_after: Option<u32> = None;
        for &(m, t) in &b.ms {
            let what = match m {
                0 | 1 => {
                    stop_after = Some(m);
                    continue;
                }
                2 | 30 => {
                    stop_after = Some(m);
                    continue;
                }
                3 | 4 => "spindle on",
                5 => "spindle stop",
                6 => "tool change",
                7 | 8 => "coolant on",
                9 => "coolant off",
                48..=53 => "override switches",
                60 => "pallet change pause",
                17 | 18 | 84 => "stepper motors on or off",
                61 => "set current tool",
                62..=68 => "digital or analog output",
                70..=73 => "modal state save and restore",
                100..=199 => "user-defined M code",
                300.. => "machine-specific M code",
                _ => return Err(format!("`{t}`: unknown M code")),
            };
            self.ignore(format!("M{m}"), what, line);
        }
        Ok(stop_after)
    }

    /// The modal G codes; the non-modal code of the block, if any.
    pub(super) fn modal_codes<'b>(
        &mut self,
        b: &Block<'b>,
        line: usize,
    ) -> core::result::Result<Option<(u32, u32, &'b str)>, String> {
        // 11: dwell (g-code.html#gcode:g4)
        let mut non_modal: Option<(u32, u32, &str)> = None;
        for &(g, minor, t) in &b.gs {
            match (g, minor) {
                (0..=3, 0) => self.motion = Some(g),
                (80, 0) => {
                    // beside a motion code (`G80 G00`, `G0 G80`) the motion holds
                    if !b.gs.iter().any(|x| matches!((x.0, x.1), (0..=3, 0))) {
                        self.motion = None;
                    }
                    self.ignore("G80".into(), "cancel canned cycle", line);
                }
                (4, 0) | (10, 0) | (28, 0) | (30, 0) | (53, 0) | (92, 0) => {
                    if non_modal.is_some() && g != 53 {
                        return Err(format!("`{t}`: two codes of the non-modal group in one block"));
                    }
                    if g != 53 {
                        non_modal = Some((g, minor, t));
                    }
                }
                (28 | 30, 1) => self.ignore(
                    format!("G{g}.1"),
                    "store the home position (G28/G30 go to the robot's home pose)",
                    line,
                ),
                (92, 1) => {
                    self.g92 = Vector2::zeros();
                    self.g92_saved = Vector2::zeros();
                }
                (92, 2) => self.g92 = Vector2::zeros(),
                (92, 3) => self.g92 = self.g92_saved,
                (17, 0) => self.plane = 17,
                // (its arcs are noted where the first is followed)
                (18, 0) | (19, 0) => self.plane = g,
                (20, 0) => self.units = 0.0254,
                (21, 0) => self.units = 1e-3,
                (40, 0) => self.ignore("G40".into(), "cutter compensation off", line),
                (43, _) | (49, 0) => self.ignore(
                    format!("G{g}{}", if minor > 0 { format!(".{minor}") } else { String::new() }),
                    "tool length offset",
                    line,
                ),
                (54..=59, 0) => self.coord = (g - 54) as usize,
                (59, 1..=3) => self.coord = 5 + minor as usize,
                (61, 0 | 1) => self.tolerance = Some(0.0),
                (64, 0) => {
                    // g-code.html#gcode:g64: P the tolerance, Q the naive CAM detector
                    for c in ['P', 'Q'] {
                        if b.get(c).is_some_and(|v| !(v >= 0.0)) {
                            return Err(format!("`{}`: G64's tolerance must not be negative", b.text_of(c)));
                        }
                    }
                    self.tolerance = b.get('P').map(|p| p * self.units * self.opt.scale);
                    self.naive =
                        b.get('Q').map(|q| q.abs() * self.units * self.opt.scale).filter(|q| *q > 0.0);
                    if b.get('P').is_none() {
                        self.tolerance = None;
                    }
                }
                (90, 0) => self.absolute = true,
                (91, 0) => self.absolute = false,
                (90, 1) => self.arc_absolute = true,
                (91, 1) => self.arc_absolute = false,
                // units per minute: the feed mode this reader follows, set as G21 or G90 set
                // theirs (it was warned of as ignored, the warning saying it was followed)
                (94, 0) => {}
                (97, 0) => self.ignore("G97".into(), "spindle RPM mode", line),
                (98 | 99, 0) => self.ignore(format!("G{g}"), "canned cycle return level", line),
                (g, m) => {
                    return Err(format!(
                        "`{t}`: unknown G code G{g}{}",
                        if m > 0 { format!(".{m}") } else { String::new() }
                    ));
                }
            }
        }
        Ok(non_modal)
    }

    /// The non-modal group (G4, G10, G28/G30, G92); whether it was the whole block.
    pub(super) fn non_modal(
        &mut self,
        b: &Block<'_>,
        code: (u32, u32, &str),
        line: usize,
    ) -> core::result::Result<bool, String> {
        let (g, _, t) = code;
        let axes_given = "XYCZABUVW".chars().any(|c| b.get(c).is_some());
        // 20: home, coordinate data, offsets
        match g {
            4 => {
                // G4 P: dwell P seconds
                let p = b.get('P').ok_or_else(|| format!("`{t}`: a dwell needs P (seconds)"))?;
                if !(p >= 0.0) {
                    return Err(format!("`{t}`: the dwell P must not be negative"));
                }
                if p >= LONG_DWELL {
                    // Marlin and some plotter firmwares read G4 P in milliseconds (and S in
                    // seconds): a program written for them dwells a thousand times longer here.
                    // Summarised once (a plotter program has one per pen lift).
                    let d = self.long_dwells.get_or_insert((line, p, 0, 0.0));
                    d.2 += 1;
                    d.3 += p;
                }
                self.push_dwell(p, line);
            }
            10 => self.g10(&|c| b.get(c), t, line)?,
            28 | 30 => {
                // g-code.html#gcode:g28-g28.1: to the intermediate point of the given axes,
                // then home for those axes (all of them if none is given)
                let xy_given = b.get('X').is_some() || b.get('Y').is_some();
                if xy_given {
                    let mid = self.target(b.get('X'), b.get('Y'), false);
                    self.push_line(
                        mid,
                        self.psi,
                        Motion::Rapid,
                        self.opt.limits.speed,
                        Source { line, code: t },
                    )?;
                }
                self.track_axes(&|c| b.get(c), line);
                if xy_given || !axes_given {
                    let home = (self.opt.home.xy() - self.opt.origin) / self.opt.scale;
                    let psi = if b.get('C').is_some() || !axes_given { self.opt.home.z } else { self.psi };
                    self.push_line(
                        home,
                        psi,
                        Motion::Rapid,
                        self.opt.limits.speed,
                        Source { line, code: t },
                    )?;
                }
                return Ok(true);
            }
            92 => {
                // G92: the current point gets the given coordinates
                let cur = self.pos - self.offsets[self.coord];
                if let Some(x) = b.get('X') {
                    self.g92.x = cur.x - x * self.units;
                }
                if let Some(y) = b.get('Y') {
                    self.g92.y = cur.y - y * self.units;
                }
                self.g92_saved = self.g92;
                return Ok(true);
            }
            _ => {}
        }
        Ok(g == 10)
    }

    /// The motion of the block (G0–G3 with the axes it gives).
    pub(super) fn motion_of(&mut self, b: &Block<'_>, line: usize) -> core::result::Result<(), String> {
        let machine = b.gs.iter().any(|g| g.0 == 53 && g.1 == 0);
        // 21: motion
        // (K is an arc word outside the XY plane: a YZ arc may give only Z and K)
        let arc_words = b.get('I').is_some()
            || b.get('J').is_some()
            || b.get('R').is_some()
            || (self.plane != 17 && b.get('K').is_some());
        let plane_axes = b.get('X').is_some() || b.get('Y').is_some() || b.get('C').is_some();
        if plane_axes || arc_words {
            let Some(mode) = self.motion else {
                return Err(format!(
                    "`{}`: coordinates without a motion mode (G0, G1, G2 or G3)",
                    b.words.iter().find(|w| "XYCIJR".contains(w.letter)).map_or("", |w| w.text)
                ));
            };
            if machine && !self.absolute {
                return Err("`G53`: machine coordinates need absolute distances (G90)".into());
            }
            let end = self.target(b.get('X'), b.get('Y'), machine);
            let psi_end = match b.get('C') {
                None => self.psi,
                Some(deg) if self.absolute => deg.to_radians(),
                Some(deg) => self.psi + deg.to_radians(),
            };
            let mode_text = b.gs.iter().find(|g| g.0 <= 3).map_or(format!("G{mode}"), |g| g.2.to_string());
            match mode {
                0 | 1 => {
                    if arc_words || b.get('K').is_some() {
                        return Err(format!("`{mode_text}`: I, J, K or R on a straight move"));
                    }
                    let (motion, speed) = if mode == 0 {
                        (Motion::Rapid, self.opt.limits.speed)
                    } else {
                        (
                            Motion::Feed,
                            self.feed.ok_or_else(|| format!("`{mode_text}`: G1 without a feed rate F"))?,
                        )
                    };
                    self.push_line(end, psi_end, motion, speed, Source { line, code: &mode_text })?;
                }
                _ => {
                    let speed =
                        self.feed.ok_or_else(|| format!("`{mode_text}`: G{mode} without a feed rate F"))?;
                    if self.plane != 17 {
                        self.push_projected_arc(b, end, mode == 3, speed, Source { line, code: &mode_text })?;
                    } else {
                        self.push_arc(
                            end,
                            psi_end,
                            mode == 3,
                            &|c| b.get(c),
                            speed,
                            Source { line, code: &mode_text },
                        )?;
                    }
                }
            }
        }
        Ok(())
    }

    pub(super) fn finish_block(
        &mut self,
        stop_after: Option<u32>,
        line: usize,
    ) -> core::result::Result<(), String> {
        match stop_after {
            // m-code.html#mcode:m0-m1: a program stop (M1 optional: taken)
            Some(0 | 1) => self.push_dwell(0.0, line),
            // m-code.html#mcode:m2-m30: the end
            Some(_) => {
                self.flush_run();
                self.ended = true;
            }
            None => {}
        }
        Ok(())
    }

    /// G10 L2 / L20 (g-code.html#gcode:g10-l2, #gcode:g10-l20).
    pub(super) fn g10(
        &mut self,
        get: &dyn Fn(char) -> Option<Real>,
        t: &str,
        line: usize,
    ) -> core::result::Result<(), String> {
        let l = get('L').ok_or_else(|| format!("`{t}`: G10 needs L (2 or 20 set a work offset)"))?;
        if l == 1.0 || l == 10.0 || l == 11.0 {
            self.ignore(format!("G10 L{l}"), "tool table", line);
            return Ok(());
        }
        if l != 2.0 && l != 20.0 {
            return Err(format!("`{t}` L{l}: only G10 L2 and L20 (work offsets) can be followed"));
        }
        if get('R').is_some_and(|r| r != 0.0) {
            return Err(format!("`{t}` R: rotated coordinate systems cannot be followed"));
        }
        let p = get('P').unwrap_or(0.0);
        if !((0.0..=9.0).contains(&p) && p.fract() == 0.0) {
            return Err(format!("`{t}` P{p}: the coordinate system must be 0 (the current one) to 9"));
        }
        let k = if p == 0.0 { self.coord } else { p as usize - 1 };
        let cur = self.pos - self.g92;
        for (axis, c) in [('X', 0), ('Y', 1)] {
            if let Some(v) = get(axis) {
                self.offsets[k][c] = if l == 2.0 { v * self.units } else { cur[c] - v * self.units };
            }
        }
        Ok(())
    }

    /// The machine position of a move's end from its X, Y words.
    pub(super) fn target(&self, x: Option<Real>, y: Option<Real>, machine: bool) -> Vector2<Real> {
        let off = if machine { Vector2::zeros() } else { self.offset() };
        let axis = |v: Option<Real>, c: usize| match v {
            None => self.pos[c],
            Some(v) if self.absolute || machine => off[c] + v * self.units,
            Some(v) => self.pos[c] + v * self.units,
        };
        Vector2::new(axis(x, 0), axis(y, 1))
    }

    /// Millimetres per program unit (G20: 25.4, G21: 1).
    pub(super) fn mm_per_unit(&self) -> Real {
        if self.units == 0.0254 { 25.4 } else { 1.0 }
    }

    pub(super) fn track_axes(&mut self, get: &dyn Fn(char) -> Option<Real>, line: usize) {
        for (k, axis) in OTHER_AXES.iter().enumerate() {
            if let Some(v) = get(*axis) {
                // (linear axes in mm, whatever the units of the block: a program may switch)
                let v = if linear(k) { v * self.mm_per_unit() } else { v };
                let prev = self.tracked[k].map_or(0.0, |t| t.value);
                let value = if self.absolute { v } else { prev + v };
                let t = self.tracked[k].get_or_insert(Tracked {
                    value,
                    blocks: 0,
                    first: line,
                    lo: value,
                    hi: value,
                });
                t.blocks += 1;
                t.value = value;
                t.lo = t.lo.min(value);
                t.hi = t.hi.max(value);
            }
        }
    }
}

impl Iterator for Segments<'_> {
    type Item = Result<SegmentSpec>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_item()
            .map(|r| r.map_err(|e| Error::Gcode(GcodeError::Program { refused: vec![e], more: 0 })))
    }
}
