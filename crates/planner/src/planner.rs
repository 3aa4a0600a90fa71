//! `plan_and_act`: select the goal, generate the action, actuate it,
//! return the delay (spec section 3.1).

use std::collections::BTreeMap;
use std::time::Duration;

use protocol::{DeviceId, Instruction, Program};
use serde::{Deserialize, Serialize};
use tracing::{debug, warn};
use world::{Grabbers, Player, World};

use crate::action::{Check, Ctx};
use crate::comms::{Comms, OneShot};
use crate::params::PlannerParams;
use crate::strategy::{AttackerStrategy, DefenderStrategy, Strategy};

/// What the planner decided in one run, and why (for logs and replays).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Decision {
    /// World time of the decision.
    pub time: Duration,
    pub player: Player,
    /// The goal selected; `None` when our robot is not tracked.
    pub goal: Option<String>,
    /// The action performed; `None` if none was possible.
    pub action: Option<String>,
    /// Every precondition tested, in order.
    pub checks: Vec<Check>,
    /// The program sent, in assembler text (`spin -900; move 300`).
    pub program: Option<String>,
    /// Why sending failed, if it did.
    pub error: Option<String>,
    pub delay: Duration,
}

/// How often each goal and action ran.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PlannerStats {
    pub runs: u64,
    pub goals: BTreeMap<String, u64>,
    pub actions: BTreeMap<String, u64>,
    pub send_errors: u64,
}

/// Plans for one of our robots.
pub struct Planner {
    player: Player,
    device: DeviceId,
    strategy: Box<dyn Strategy>,
    params: PlannerParams,
    last: Option<Decision>,
    stats: PlannerStats,
}

impl Planner {
    /// A planner for our `player`, reached on the radio as `device`.
    pub fn new(
        player: Player,
        device: DeviceId,
        strategy: Box<dyn Strategy>,
        params: PlannerParams,
    ) -> Self {
        Planner {
            player,
            device,
            strategy,
            params,
            last: None,
            stats: PlannerStats::default(),
        }
    }

    /// Our attacker, with the spec's strategy (tables 1-5).
    pub fn attacker(device: DeviceId, params: PlannerParams) -> Self {
        Planner::new(Player::Attacker, device, Box::new(AttackerStrategy), params)
    }

    /// Our defender, with the defender strategy (README tables).
    pub fn defender(device: DeviceId, params: PlannerParams) -> Self {
        Planner::new(Player::Defender, device, Box::new(DefenderStrategy), params)
    }

    pub fn player(&self) -> Player {
        self.player
    }
    pub fn device(&self) -> DeviceId {
        self.device
    }
    pub fn params(&self) -> &PlannerParams {
        &self.params
    }
    pub fn last_decision(&self) -> Option<&Decision> {
        self.last.as_ref()
    }
    pub fn stats(&self) -> &PlannerStats {
        &self.stats
    }

    /// Select the goal for the world, generate its action, actuate it
    /// through `comms` (at most one send) and return the delay until the
    /// planner should run again. The world learns the grabber state the
    /// program leaves (open, close; a kick leaves them open).
    pub fn plan_and_act(&mut self, world: &mut World, comms: &mut dyn Comms) -> Duration {
        self.stats.runs += 1;
        let mut decision = Decision {
            time: world.time(),
            player: self.player,
            goal: None,
            action: None,
            checks: Vec::new(),
            program: None,
            error: None,
            delay: self.params.default_delay,
        };
        let mut sent: Option<Program> = None;
        {
            let ctx = Ctx {
                world,
                player: self.player,
                device: self.device,
                params: &self.params,
            };
            if ctx.me().is_none() {
                debug!(robot = self.player.name(), "not tracked: no plan");
            } else {
                let goal = self.strategy.select_goal(&ctx);
                decision.goal = Some(goal.name().to_string());
                *self.stats.goals.entry(goal.name().to_string()).or_default() += 1;
                if let Some(action) = goal.generate_action(ctx, &mut decision.checks) {
                    decision.action = Some(action.name().to_string());
                    *self
                        .stats
                        .actions
                        .entry(action.name().to_string())
                        .or_default() += 1;
                    decision.delay = action.get_delay();
                    let mut guard = OneShot {
                        inner: comms,
                        calls: 0,
                    };
                    match action.perform(&mut guard) {
                        Ok(p) => sent = p,
                        Err(e) => {
                            warn!(
                                robot = self.player.name(),
                                action = action.name(),
                                "send failed: {e}"
                            );
                            decision.error = Some(e.to_string());
                            self.stats.send_errors += 1;
                        }
                    }
                }
            }
        }
        if let Some(p) = &sent {
            decision.program = Some(program_text(p));
            if let Some(g) = grabber_effect(p) {
                world.record_grabbers(self.player, g);
            }
        }
        let delay = decision.delay;
        self.last = Some(decision);
        delay
    }
}

/// The grabber state a program leaves behind, if it touches them.
pub fn grabber_effect(p: &Program) -> Option<Grabbers> {
    p.instructions().iter().rev().find_map(|i| match i {
        Instruction::OpenGrabbers | Instruction::Kick(_) => Some(Grabbers::Open),
        Instruction::CloseGrabbers => Some(Grabbers::Closed),
        _ => None,
    })
}

/// `spin -900; move 300`
pub fn program_text(p: &Program) -> String {
    p.instructions()
        .iter()
        .map(|i| i.to_string())
        .collect::<Vec<_>>()
        .join("; ")
}
