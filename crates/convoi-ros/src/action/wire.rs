//! The action messages as ros2-client carries them: convoi's message types
//! wrapped for ros2-client's `Message` trait, goal ids and stamps converted,
//! and the cancel request's goal info read out (ros2-client keeps that field
//! private).

use super::goals::GoalId;
use crate::cdr;
use ros2_client::action::CancelGoalRequest;
use ros2_client::builtin_interfaces::Time;
use ros2_client::unique_identifier_msgs::UUID;
use serde::{Deserialize, Serialize};

/// A convoi message as ros2-client takes it: the same bytes on the wire
/// (`serde(transparent)`), with ros2-client's `Message` trait, which convoi
/// cannot implement on convoi-msgs' types (orphan rule). Clients made with
/// ros2-client (the tests) use it too.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Wire<T>(pub T);

impl<T: Serialize + serde::de::DeserializeOwned> ros2_client::Message for Wire<T> {}

/// ros2-client's UUID of `id`.
pub fn uuid(id: GoalId) -> UUID {
    UUID {
        uuid: uuid::Uuid::from_bytes(id.0),
    }
}

/// The goal id of ros2-client's UUID.
pub fn goal_id(uuid: UUID) -> GoalId {
    GoalId(uuid.uuid.into_bytes())
}

/// ROS time from nanoseconds since the epoch.
pub fn time(ns: i64) -> Time {
    Time::from_nanos(ns)
}

/// `action_msgs/GoalInfo` as on the wire.
#[derive(Debug, Deserialize)]
struct WireGoalInfo {
    goal_id: [u8; 16],
    sec: i32,
    nanosec: u32,
}

/// The goal id and stamp (ns since the epoch) of a cancel request, read
/// through its CDR bytes: ros2-client keeps `goal_info` private.
pub fn cancel_target(request: &CancelGoalRequest) -> Result<(GoalId, i64), String> {
    let bytes = cdr::encode(request).map_err(|e| e.to_string())?;
    let info: WireGoalInfo =
        cdr::decode(&bytes, "action_msgs/srv/CancelGoal_Request").map_err(|e| e.to_string())?;
    let ns = i64::from(info.sec) * 1_000_000_000 + i64::from(info.nanosec);
    Ok((GoalId(info.goal_id), ns))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cancel_request_is_read_through_its_bytes() {
        let id = [7u8; 16];
        // action_msgs/srv/CancelGoal_Request: goal_info (uuid, stamp).
        let bytes = cdr::encode(&(id, 12i32, 345u32)).unwrap();
        let request: CancelGoalRequest = cdr::decode(&bytes, "CancelGoal_Request").unwrap();
        assert_eq!(
            cancel_target(&request).unwrap(),
            (GoalId(id), 12_000_000_345)
        );
        assert_eq!(goal_id(uuid(GoalId(id))), GoalId(id));
        assert_eq!(time(12_000_000_345).to_nanos(), 12_000_000_345);
    }

    #[derive(Debug, Clone, Serialize, Deserialize)]
    struct Reached {
        reached: i32,
        message: String,
    }

    /// The bytes are the IDL's: `Wire` adds nothing, fields in order, CDR
    /// alignment (int8 status, 3 bytes padding, then the result).
    #[test]
    fn action_messages_have_the_idl_layout() {
        use ros2_client::action::{GetResultResponse, GoalStatusEnum, SendGoalRequest};
        let response = GetResultResponse {
            status: GoalStatusEnum::Succeeded,
            result: Wire(Reached {
                reached: 3,
                message: "ok".into(),
            }),
        };
        let mut want = vec![0, 1, 0, 0, 4, 0, 0, 0, 3, 0, 0, 0, 3, 0, 0, 0];
        want.extend_from_slice(b"ok\0");
        assert_eq!(cdr::encode(&response).unwrap(), want);

        let request = SendGoalRequest {
            goal_id: uuid(GoalId([9; 16])),
            goal: Wire(5i32),
        };
        let mut want = vec![0, 1, 0, 0];
        want.extend_from_slice(&[9; 16]);
        want.extend_from_slice(&[5, 0, 0, 0]);
        assert_eq!(cdr::encode(&request).unwrap(), want);
    }
}
