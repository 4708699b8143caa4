//! `nav2_msgs/SpeedLimit` as a cap on the linear velocity: a percentage of
//! the platform's maximum or an absolute speed; 0 means no limit (Nav2's
//! speed filter convention).

/// A speed limit as Nav2 sends it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedLimit {
    /// Whether `limit` is a percentage of the maximum speed (else m/s).
    pub percentage: bool,
    /// The limit: percent (0, 100] or m/s; 0 = no limit.
    pub limit: f64,
}

/// A speed limit that cannot be applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpeedLimitError {
    /// Negative or not finite.
    #[error("speed_limit = {0} is not a limit (0 for none, else positive)")]
    Invalid(f64),
    /// A percentage above 100.
    #[error("speed_limit = {0} % is above 100 %")]
    AboveFull(f64),
}

impl SpeedLimit {
    /// The largest |v| allowed on a platform whose maximum is `v_max`
    /// (`None`: no limit beyond the platform's own).
    pub fn cap(self, v_max: f64) -> Result<Option<f64>, SpeedLimitError> {
        if !self.limit.is_finite() || self.limit < 0.0 {
            return Err(SpeedLimitError::Invalid(self.limit));
        }
        if self.limit == 0.0 {
            return Ok(None);
        }
        if self.percentage {
            if self.limit > 100.0 {
                return Err(SpeedLimitError::AboveFull(self.limit));
            }
            Ok(Some(v_max.abs() * self.limit / 100.0))
        } else {
            Ok(Some(self.limit.min(v_max.abs())))
        }
    }
}
