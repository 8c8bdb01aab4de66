//! The review tools' state: the recording path, the last message and the live zenoh
//! publisher, kept by the workbench beside its [`State`] and driven from the frame loop
//! (publishing goes on while the Review section is collapsed).

use super::state::State;

/// What the Review section remembers between frames.
#[derive(Debug)]
pub struct Review {
    pub path: String,
    pub message: Option<(bool, String)>,
    #[cfg(feature = "publish")]
    pub publish: Publish,
}

#[cfg(feature = "publish")]
#[derive(Debug)]
pub struct Publish {
    pub on: bool,
    pub endpoint: String,
    /// The open zenoh publisher while publishing.
    pub session: Option<crate::publish::Publisher>,
    /// Fingerprint of the scene and runs last published ([`content_key`]).
    pub sent: Option<u64>,
    /// Timeline time of the crane states last published, s.
    pub sent_time: Option<f64>,
    /// Sequence number of the next state message.
    seq: u64,
    /// Since when every publisher has matched a subscriber (sending waits
    /// [`crate::publish::SETTLE`]).
    pub matched_since: Option<std::time::Instant>,
    encoder: Option<crate::publish::StateEncoder>,
}

impl Default for Review {
    fn default() -> Self {
        Review {
            path: "craneplan.rrd".to_string(),
            message: None,
            #[cfg(feature = "publish")]
            publish: Publish {
                on: false,
                endpoint: crate::publish::DEFAULT_ENDPOINT.to_string(),
                session: None,
                sent: None,
                sent_time: None,
                seq: 0,
                matched_since: None,
                encoder: None,
            },
        }
    }
}

impl Review {
    /// Publish what changed since the last frame (with the toggle on); an error switches
    /// publishing off and is shown in the section.
    pub fn update(&mut self, ctx: &egui::Context, state: &State) {
        #[cfg(feature = "publish")]
        if let Err(e) = publish_changes(ctx, state, &mut self.publish) {
            self.message = Some((false, e));
        }
        #[cfg(not(feature = "publish"))]
        let _ = (ctx, state);
    }
}

/// What the published scene and trajectories depend on: the problem and each result.
#[cfg(feature = "publish")]
fn content_key(state: &State) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    state.problem_revision.hash(&mut h);
    for r in &state.results {
        (r.planner as usize, r.problem_revision, r.outcome.trajectory.len()).hash(&mut h);
        r.outcome.compute_time_s.to_bits().hash(&mut h);
        if let Some(q) = r.outcome.trajectory.q.last() {
            q.iter().for_each(|x| x.to_bits().hash(&mut h));
        }
    }
    h.finish()
}

/// With the toggle on: send the scene and the runs when they changed, and the crane
/// states at the timeline's time whenever it moved (playing or scrubbing).
#[cfg(feature = "publish")]
fn publish_changes(ctx: &egui::Context, state: &State, p: &mut Publish) -> Result<(), String> {
    use crate::publish::{
        Publisher, Role, SETTLE, StateEncoder, check_endpoint, scene_payload, trajectory_payload,
    };
    if !p.on {
        return Ok(());
    }
    if p.session.is_none() {
        let opened = check_endpoint(&p.endpoint).and_then(|()| Publisher::open(&p.endpoint, Role::Connect));
        match opened {
            Ok(s) => p.session = Some(s),
            Err(e) => {
                p.on = false;
                return Err(format!("{e:#}"));
            }
        }
    }
    let Some(session) = p.session.as_mut() else { return Ok(()) };
    for r in &state.results {
        session.declare_planner(r.planner.name()).map_err(|e| format!("{e:#}"))?;
    }
    if !session.matching() {
        // No viewer yet (or a new key not matched): zenoh would drop what we send. Look
        // again shortly, without blocking the UI.
        p.matched_since = None;
        ctx.request_repaint_after(std::time::Duration::from_millis(200));
        return Ok(());
    }
    let since = *p.matched_since.get_or_insert_with(std::time::Instant::now);
    if since.elapsed() < SETTLE {
        ctx.request_repaint_after(SETTLE);
        return Ok(());
    }
    let m = &*state.model;
    let key = content_key(state);
    if p.sent != Some(key) {
        session.put_scene(&scene_payload(m, state.scenario())).map_err(|e| format!("{e:#}"))?;
        for r in &state.results {
            let doc =
                trajectory_payload(m, r.planner.name(), &r.outcome.trajectory, Some(&r.problem.goal_qa));
            session.put_trajectory(r.planner.name(), &doc).map_err(|e| format!("{e:#}"))?;
        }
        p.sent = Some(key);
        p.sent_time = None;
    }
    let t = state.timeline.time;
    if p.sent_time != Some(t) && !state.results.is_empty() {
        let encoder = p.encoder.get_or_insert_with(|| StateEncoder::new(m));
        for r in &state.results {
            let (q, _) = r.outcome.trajectory.sample(t);
            let doc = encoder.payload(m, r.planner.name(), p.seq, t, &q);
            session.put_state(r.planner.name(), &doc).map_err(|e| format!("{e:#}"))?;
        }
        p.seq += 1;
        p.sent_time = Some(t);
    }
    Ok(())
}
