//! Listening: how each message the robot receives updates what it knows
//! of the others (the paper's `completed_robots`, `can_my_row_move`, CLAIM
//! and OCCUPIED, and our AT_START, STAGED and HEARTBEAT).

use super::*;

impl RowRobot {
    pub(super) fn hear(&mut self, inputs: &Inputs<'_>) {
        let now = inputs.now;
        for env in inputs.inbox {
            let from = env.from as usize;
            if self.gossip.get(from).is_some_and(|g| g.failed()) {
                // Failure is final: a robot declared failed is ignored.
                continue;
            }
            if let Some(p) = self.peers.get_mut(from) {
                p.last_heard = now;
            }
            let left = match &env.msg {
                Message::AtStart { robot, .. } | Message::Claim { robot, .. } => Some(*robot),
                Message::Heartbeat(hb)
                    if matches!(
                        hb.progress,
                        Progress::ToStart | Progress::AtStart | Progress::ToTarget
                    ) =>
                {
                    Some(hb.robot)
                }
                _ => None,
            };
            if let Some(d) = left.and_then(|r| self.departed_seen.get_mut(r as usize)) {
                d.get_or_insert(now);
            }
            if !matches!(env.msg, Message::Heartbeat(_)) {
                self.last_news = now;
            }
            match &env.msg {
                Message::RowRobotDone { row, robot } => {
                    self.completed_robots
                        .entry(*row)
                        .or_default()
                        .insert(*robot);
                }
                Message::RowMoving { row } => {
                    if row + 2 == self.plan.row {
                        self.can_my_row_move = true;
                    }
                }
                Message::AtStart { row, robot } => {
                    if *row == self.plan.row && !self.arrived() {
                        self.arrived_before.insert(*robot);
                    }
                }
                Message::Claim { target, .. } => {
                    self.claimed.insert(*target);
                }
                Message::Occupied { robot, target, pos } => {
                    self.occupied.insert(*target);
                    if let Some(p) = self.peers.get_mut(*robot as usize) {
                        p.pos = Some(*pos);
                    }
                }
                Message::Staged { robot, step } => {
                    self.staged.entry(*step).or_default().insert(*robot);
                }
                Message::Heartbeat(hb) => {
                    if self.hear_heartbeat(hb) {
                        self.last_news = now;
                    }
                }
                // Relays are unwrapped by `Relaying` before they get here.
                Message::Relay { .. }
                | Message::Reached { .. }
                | Message::Halted(_)
                | Message::News(_) => {}
            }
        }
    }

    /// Folds a heartbeat in: everything its sender's event messages said,
    /// and what it knows of failures. Returns whether it told anything new.
    pub(super) fn hear_heartbeat(&mut self, hb: &Heartbeat) -> bool {
        let me = self.cfg.id;
        let timeout = self.fail_timeout();
        let mut news = false;
        for &f in &hb.failed {
            if f == me {
                self.state = State::Evicted;
            } else {
                news |= self.declare_failed(f as usize);
            }
        }
        // Gossip: a heartbeat number newer than any known proves its robot
        // alive since this robot last had news of it.
        // The window runs from `heard_from` to the roster's end, then on
        // from its start.
        let n = self.gossip.len();
        let from = (hb.heard_from as usize).min(n);
        let (tail, head) = hb.heard.split_at(hb.heard.len().min(n - from));
        let now = self.now;
        for (start, window) in [(from, tail), (0, head)] {
            let end = (start + window.len()).min(n);
            let known = self.gossip[start..end].iter_mut().zip(window);
            for (j, (k, &g)) in (start..).zip(known) {
                if k.is_news(g) && j != me as usize {
                    k.raise(g);
                    self.peers[j].last_heard = now;
                }
            }
        }
        let Some(row) = self.row_of(hb.robot) else {
            return news;
        };
        let j = hb.robot as usize;
        let was = self.stopped(j);
        let Some(p) = self.peers.get_mut(j) else {
            return news;
        };
        if p.seq.is_some_and(|s| s >= hb.seq) {
            return news;
        }
        // Heartbeat numbers skipped since the newest one were lost (or are
        // late, which counts the same for the detector). A silence longer
        // than the failure timeout is an absence (out of reach, a split
        // local radio), not loss: at the loss rate that sized the timeout
        // it has probability below FALSE_SUSPICION_P, so leaving it out
        // does not bias the estimate, and counting it would stretch the
        // timeout without end.
        let skipped = p.seq.map_or(0, |s| hb.seq - s - 1);
        let absence = f64::from(skipped) * self.beat.period() > timeout;
        self.loss.heard(skipped, absence);
        if hb.loss.is_finite() {
            p.loss = Some(hb.loss.clamp(0.0, 1.0));
            p.loss_fresh = true;
        }
        news |= p.progress != Some(hb.progress) || p.target != hb.target;
        p.seq = Some(hb.seq);
        p.progress = Some(hb.progress);
        p.target = hb.target;
        p.pos = Some(hb.pos);
        p.settled = hb.settled;
        let facts = (hb.progress, hb.target, hb.staged, hb.row_moving);
        let same_facts = p.facts == Some(facts);
        p.facts = Some(facts);
        let known = &mut self.gossip[j];
        known.at_least(hb.seq.saturating_add(1));
        let stopped = known.failed() || hb.progress == Progress::Blocked;
        self.stopped_count = self.stopped_count + u32::from(stopped) - u32::from(was);
        if same_facts {
            // Everything below only adds to sets it was added to before.
            return news;
        }
        if let Some(s) = hb.staged {
            // No honest robot stages past the plan's last step.
            let last = self.plan.staging.len().saturating_sub(1) as u32;
            for step in 0..=s.min(last) {
                self.staged.entry(step).or_default().insert(hb.robot);
            }
        }
        let beyond = |q: Progress| hb.progress >= q && hb.progress != Progress::Blocked;
        if row == self.plan.row && beyond(Progress::AtStart) && !self.arrived() {
            self.arrived_before.insert(hb.robot);
        }
        if let (true, Some(t)) = (beyond(Progress::ToTarget), hb.target) {
            self.claimed.insert(t);
        }
        if hb.progress == Progress::Done {
            self.completed_robots
                .entry(row)
                .or_default()
                .insert(hb.robot);
            if let Some(t) = hb.target {
                self.occupied.insert(t);
            }
        }
        if hb.row_moving && row + 2 == self.plan.row {
            self.can_my_row_move = true;
        }
        news
    }
}
