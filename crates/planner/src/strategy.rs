//! Goal selection (the spec's `select_goal(world)`): one strategy per role.

use world::Possession;

use crate::action::Ctx;
use crate::goal::*;

/// Chooses the goal for one of our robots from the world.
pub trait Strategy {
    fn name(&self) -> &'static str;
    fn select_goal(&self, ctx: &Ctx<'_>) -> Box<dyn Goal>;
}

/// The attacker: spec table 5, goal by who has the ball.
#[derive(Clone, Copy, Debug, Default)]
pub struct AttackerStrategy;

impl AttackerStrategy {
    /// Spec table 5.
    pub fn goal_for(possession: Possession) -> Box<dyn Goal> {
        match possession {
            Possession::OurAttacker => Box::new(Score),
            Possession::OurDefender => Box::new(AttackPosition),
            Possession::TheirAttacker => Box::new(AttackPosition),
            Possession::TheirDefender => Box::new(AttackerBlock),
            Possession::Free => Box::new(GetBall),
        }
    }
}

impl Strategy for AttackerStrategy {
    fn name(&self) -> &'static str {
        "attacker"
    }
    fn select_goal(&self, ctx: &Ctx<'_>) -> Box<dyn Goal> {
        Self::goal_for(ctx.world.possession())
    }
}

/// The defender: see the defender's goal table in the crate README.
#[derive(Clone, Copy, Debug, Default)]
pub struct DefenderStrategy;

impl Strategy for DefenderStrategy {
    fn name(&self) -> &'static str {
        "defender"
    }
    fn select_goal(&self, ctx: &Ctx<'_>) -> Box<dyn Goal> {
        let w = ctx.world;
        match w.possession() {
            Possession::OurDefender => Box::new(PassToAttacker),
            Possession::OurAttacker | Possession::TheirAttacker | Possession::TheirDefender => {
                Box::new(DefendGoal)
            }
            Possession::Free => {
                if w.intercept_point().is_some() {
                    Box::new(Intercept)
                } else if w
                    .ball()
                    .is_some_and(|b| w.pitch().half(w.our_side()).contains(b.pos))
                {
                    Box::new(Clear)
                } else {
                    Box::new(DefendGoal)
                }
            }
        }
    }
}
