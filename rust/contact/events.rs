//! The contact model's parameters and the impacts it reports.

use crate::error::{Error, Result};

/// Material and numerical parameters of the contact model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// Newton coefficient of restitution `e ∈ [0, 1]` (0: plastic, 1: elastic).
    pub restitution: f64,
    /// Coulomb friction coefficient `μ ≥ 0`.
    pub friction: f64,
    /// Approach speed (m/s) below which an impact is treated as plastic (`e = 0`).
    pub restitution_threshold: f64,
    /// Overlap depth (m) tolerated without positional correction; gaps below it count as touching.
    pub slop: f64,
    /// Fraction of a deeper overlap removed per step, in `[0, 1]`.
    pub recovery: f64,
}

impl Default for ContactParams {
    /// `e = 0.5`, `μ = 0.3` (a hard plastic or metal disc on an aluminium link), threshold
    /// 0.01 m/s, slop 0.1 mm, recovery 0.2.
    fn default() -> Self {
        ContactParams {
            restitution: 0.5,
            friction: 0.3,
            restitution_threshold: 0.01,
            slop: 1e-4,
            recovery: 0.2,
        }
    }
}

impl ContactParams {
    /// `Err` naming the first non-physical field.
    pub fn validate(&self) -> Result<()> {
        let checks = [
            (
                "restitution",
                self.restitution,
                (0.0..=1.0).contains(&self.restitution),
            ),
            ("friction", self.friction, self.friction >= 0.0),
            (
                "restitution_threshold",
                self.restitution_threshold,
                self.restitution_threshold >= 0.0,
            ),
            ("slop", self.slop, self.slop >= 0.0),
            (
                "recovery",
                self.recovery,
                (0.0..=1.0).contains(&self.recovery),
            ),
        ];
        for (name, v, ok) in checks {
            if !(v.is_finite() && ok) {
                let want = match name {
                    "restitution" | "recovery" => "in [0, 1]",
                    _ => "finite and ≥ 0",
                };
                return Err(Error::param(name, format!("must be {want}, got {v}")));
            }
        }
        Ok(())
    }
}

/// One side of a contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Participant {
    /// Robot link (0-based, link 0 hangs from the grip).
    Link(usize),
    /// Free body (index into the model's bodies).
    Body(usize),
    /// Fixed wall (index into the model's obstacles).
    Obstacle(usize),
}

/// One resolved impact. The impulse acts from `first` on `second`; `first` receives its negative.
/// `first` is the robot link when the robot is involved, else a free body; `second` is a free
/// body or a wall. A sustained contact (pushing against a wall) gives one event per step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactEvent {
    /// Time, s.
    pub t: f64,
    /// Who pushes.
    pub first: Participant,
    /// Who is pushed.
    pub second: Participant,
    /// Impulse on `second` in the world frame, N·s.
    pub impulse: [f64; 2],
    /// Point of application (both sides), m.
    pub point: [f64; 2],
    /// Unit contact normal from `first` toward `second`.
    pub normal: [f64; 2],
    /// Signed gap at the impact, m (≤ one step's travel; negative when overlapping).
    pub gap: f64,
}

impl ContactEvent {
    /// The robot link involved, if any.
    pub fn link(&self) -> Option<usize> {
        match self.first {
            Participant::Link(l) => Some(l),
            _ => None,
        }
    }
    /// The free body involved (the first one for body–body contacts), if any.
    pub fn body(&self) -> Option<usize> {
        match (self.first, self.second) {
            (Participant::Body(b), _) | (Participant::Link(_), Participant::Body(b)) => Some(b),
            _ => None,
        }
    }
    /// The wall involved, if any.
    pub fn obstacle(&self) -> Option<usize> {
        match self.second {
            Participant::Obstacle(k) => Some(k),
            _ => None,
        }
    }
    /// The second free body of a body–body contact.
    pub fn other_body(&self) -> Option<usize> {
        match (self.first, self.second) {
            (Participant::Body(_), Participant::Body(b)) => Some(b),
            _ => None,
        }
    }

    /// The `(first, second)` pair that the accessors [`link`](Self::link),
    /// [`body`](Self::body), [`obstacle`](Self::obstacle) and [`other_body`](Self::other_body)
    /// describe (their inverse): link–body, link–wall, body–wall or body–body.
    pub fn participants(
        link: Option<usize>,
        body: Option<usize>,
        obstacle: Option<usize>,
        other_body: Option<usize>,
    ) -> Result<(Participant, Participant)> {
        use Participant::{Body, Link, Obstacle};
        match (link, body, obstacle, other_body) {
            (Some(l), Some(b), None, None) => Ok((Link(l), Body(b))),
            (Some(l), None, Some(k), None) => Ok((Link(l), Obstacle(k))),
            (None, Some(b), Some(k), None) => Ok((Body(b), Obstacle(k))),
            (None, Some(b), None, Some(c)) => Ok((Body(b), Body(c))),
            _ => Err(Error::param(
                "link",
                format!(
                    "link={link:?}, body={body:?}, obstacle={obstacle:?}, \
                     other_body={other_body:?} is no contact pair (link–body, link–obstacle, \
                     body–obstacle or body–other_body)"
                ),
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_are_validated() {
        let bad = ContactParams {
            restitution: 1.5,
            ..Default::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("restitution"));
        let bad = ContactParams {
            friction: f64::NAN,
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().to_string().contains("friction"));
    }
}
