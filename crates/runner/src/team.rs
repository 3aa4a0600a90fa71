//! One team's brain: its world model, its two planners and its radio.
//!
//! The same type drives a simulated team (over a `comms::ChannelLink`) and
//! a real one (over a `comms::SerialLink`): the link is a type parameter.

use std::time::Duration;

use comms::{CommsConfig, CommsEvent, CommsManager, CommsStats, Link, MessageKind};
use planner::{Comms, Decision, Planner, PlannerParams, PlannerStats, SendError};
use protocol::{DeviceId, Program};
use vision::{Detections, Geometry, Role, Team};
use world::{Grabbers, Player, Side, World, WorldParams};

use crate::RunnerError;

/// The radio id of the robot wearing `role`: the pink plate is robot `1`,
/// the green one robot `2` (as the simulator and the 2016 robots have it).
pub fn device_of(role: Role) -> DeviceId {
    match role {
        Role::Pink => DeviceId::ROBOT_1,
        Role::Green => DeviceId::ROBOT_2,
    }
}

fn other_role(role: Role) -> Role {
    match role {
        Role::Pink => Role::Green,
        Role::Green => Role::Pink,
    }
}

/// What a team is built from. Every field documents its default.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TeamConfig {
    /// World model and predictor. Default [`WorldParams::default`] (the
    /// attacker wears pink).
    pub world: WorldParams,
    /// Both planners' tuning. Default [`PlannerParams::default`].
    pub planner: PlannerParams,
    /// The radio manager. Default [`CommsConfig::default`].
    pub comms: CommsConfig,
}

/// [`planner::Comms`] over a [`CommsManager`], at a fixed `now` (the time
/// of the planner run).
pub struct CommsAdapter<'a, L: Link> {
    pub manager: &'a mut CommsManager<L>,
    pub now: Duration,
}

impl<L: Link> Comms for CommsAdapter<'_, L> {
    fn send(&mut self, robot: DeviceId, program: &Program) -> Result<(), SendError> {
        self.manager
            .send(robot, program, self.now)
            .map_err(|e| SendError(e.to_string()))
    }
}

/// Counters of one team's radio traffic beyond [`CommsStats`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TeamRadio {
    /// Send-to-ack round trips of acked programs, in ack order.
    pub round_trips: Vec<Duration>,
    /// Messages the robots sent us (debug, error, data).
    pub messages: u64,
    /// Error messages (target `e`) by their first payload byte, the
    /// firmware's error code (1 queue full: a program refused while a
    /// kick or grabber move could not be interrupted).
    pub robot_errors: std::collections::BTreeMap<u8, u64>,
    /// Link read errors seen by `poll`.
    pub poll_errors: u64,
}

/// One team: world model, attacker and defender planners, comms manager.
pub struct TeamController<L: Link> {
    team: Team,
    config: TeamConfig,
    world: World,
    /// `[attacker, defender]`.
    planners: [Planner; 2],
    /// When each planner runs next (`[attacker, defender]`).
    next_plan: [Duration; 2],
    comms: CommsManager<L>,
    radio: TeamRadio,
    /// Last world-update time (the frame time).
    last_frame: Option<Duration>,
    /// The last program each planner sent, as text (`[attacker, defender]`).
    last_program: [Option<String>; 2],
}

impl<L: Link> TeamController<L> {
    /// A team that defends the goal on `side`, talking over `link`.
    pub fn new(team: Team, side: Side, link: L, config: TeamConfig) -> Result<Self, RunnerError> {
        let comms = CommsManager::new(link, config.comms)
            .map_err(|e| RunnerError::Config(format!("comms: {e}")))?;
        let attacker_role = config.world.attacker_role;
        let planners = [
            Planner::attacker(device_of(attacker_role), config.planner.clone()),
            Planner::defender(device_of(other_role(attacker_role)), config.planner.clone()),
        ];
        Ok(TeamController {
            team,
            world: World::new(config.world.clone(), team, side),
            config,
            planners,
            next_plan: [Duration::ZERO; 2],
            comms,
            radio: TeamRadio::default(),
            last_frame: None,
            last_program: [None, None],
        })
    }

    pub fn team(&self) -> Team {
        self.team
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    /// `[attacker, defender]`.
    pub fn planners(&self) -> &[Planner; 2] {
        &self.planners
    }

    pub fn planner(&self, player: Player) -> &Planner {
        &self.planners[player_index(player)]
    }

    pub fn comms(&self) -> &CommsManager<L> {
        &self.comms
    }

    pub fn comms_stats(&self) -> &CommsStats {
        self.comms.stats()
    }

    pub fn radio(&self) -> &TeamRadio {
        &self.radio
    }

    /// The role (plate colour) of our `player`.
    pub fn role_of(&self, player: Player) -> Role {
        match player {
            Player::Attacker => self.config.world.attacker_role,
            Player::Defender => other_role(self.config.world.attacker_role),
        }
    }

    /// Start the world model afresh, defending `side` (kick-off after a
    /// goal, half-time): the robots were carried to their places, so their
    /// tracks would otherwise be rejected as impossible jumps until lost.
    /// The grabber bookkeeping is kept (carrying does not move them) and
    /// both planners run at the next frame.
    pub fn restart(&mut self, side: Side, now: Duration) {
        let grabbers: Vec<(Player, Grabbers)> = [Player::Attacker, Player::Defender]
            .into_iter()
            .map(|p| (p, self.world.grabbers(p)))
            .collect();
        self.world = World::new(self.config.world.clone(), self.team, side);
        for (p, g) in grabbers {
            self.world.record_grabbers(p, g);
        }
        self.next_plan = [now; 2];
    }

    /// Feed one frame's detections, taken at `frame_time`, to the world
    /// model. With `geometry`, headings are mapped through the camera
    /// model (right for any camera pose); without, the screen heading is
    /// taken as the pitch heading.
    pub fn observe(
        &mut self,
        detections: &Detections,
        frame_time: Duration,
        geometry: Option<&Geometry>,
    ) {
        match geometry {
            Some(g) => self
                .world
                .update_positions_mapped(detections, frame_time, &|p| g.px_to_pitch(p)),
            None => self.world.update_positions(detections, frame_time),
        }
        self.last_frame = Some(frame_time);
    }

    /// Read the radio: acks, robot messages, resends due by `now`.
    pub fn poll(&mut self, now: Duration) {
        if self.comms.poll(now).is_err() {
            self.radio.poll_errors += 1;
        }
        for e in self.comms.drain_events() {
            match e {
                CommsEvent::Acked { round_trip, .. } => self.radio.round_trips.push(round_trip),
                CommsEvent::Message { kind, payload, .. } => {
                    self.radio.messages += 1;
                    if kind == MessageKind::Error {
                        let code = payload.first().copied().unwrap_or(0);
                        *self.radio.robot_errors.entry(code).or_default() += 1;
                    }
                }
            }
        }
    }

    /// Run each planner whose delay has run out by `now` (spec 3.4: called
    /// again after the delay it returned). Nothing runs before the first
    /// frame. Returns which planners ran (`[attacker, defender]`).
    pub fn plan_due(&mut self, now: Duration) -> [bool; 2] {
        let mut ran = [false; 2];
        if self.last_frame.is_none() {
            return ran;
        }
        for (i, planner) in self.planners.iter_mut().enumerate() {
            if self.next_plan[i] > now {
                continue;
            }
            let mut adapter = CommsAdapter {
                manager: &mut self.comms,
                now,
            };
            let delay = planner.plan_and_act(&mut self.world, &mut adapter);
            // A zero delay would spin; the planner clamps, this is belt and braces.
            self.next_plan[i] = now + delay.max(Duration::from_millis(1));
            if let Some(p) = planner.last_decision().and_then(|d| d.program.clone()) {
                self.last_program[i] = Some(p);
            }
            ran[i] = true;
        }
        ran
    }

    /// The earliest time a planner is due.
    pub fn next_plan_time(&self) -> Duration {
        self.next_plan[0].min(self.next_plan[1])
    }

    /// The last decision of our `player`'s planner.
    pub fn last_decision(&self, player: Player) -> Option<&Decision> {
        self.planners[player_index(player)].last_decision()
    }

    /// The last program our `player`'s planner sent, as text.
    pub fn last_program(&self, player: Player) -> Option<&str> {
        self.last_program[player_index(player)].as_deref()
    }

    /// Both planners' counters, summed into one table per goal and action.
    pub fn planner_stats(&self) -> [&PlannerStats; 2] {
        [self.planners[0].stats(), self.planners[1].stats()]
    }
}

pub(crate) fn player_index(p: Player) -> usize {
    match p {
        Player::Attacker => 0,
        Player::Defender => 1,
    }
}
