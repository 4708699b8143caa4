//! The action server against ros2-client's `ActionClient` in one process over
//! loopback: a toy `Count` action accepted, given feedback and ended each way
//! a Nav2 server ends goals (succeeded, rejected, canceled, preempted), with
//! results asked for before and after the end, and the status array; and
//! against an independent client on Cyclone DDS (tests/dds/action_client.py,
//! rmw_cyclonedds's wire format; needs scripts/dds-test-env.sh).

use convoi_ros::action::{ActionEvent, ActionServer, ActionServerOptions, GoalId, GoalState, Wire};
use convoi_ros::msgs::{RosAction, RosMessage};
use convoi_ros::node::{NodeConfig, RosNode};
use futures::StreamExt;
use ros2_client::action::{ActionClientQosPolicies, GoalStatusEnum};
use ros2_client::action_msgs::CancelGoalResponseEnum;
use ros2_client::builtin_interfaces::Time;
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::dds::rustdds::policy::Durability as DdsDurability;
use ros2_client::dds::{ActionClient, Context, Node, ServiceMapping};
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::unique_identifier_msgs::UUID;
use ros2_client::{ActionTypeName, Name, NodeName, NodeOptions, QosProfile};
use serde::{Deserialize, Serialize};
use std::net::{IpAddr, Ipv4Addr};
use std::time::Duration;
use tokio::time::{sleep, timeout};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct CountGoal {
    target: i32,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
struct CountResult {
    reached: i32,
    message: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct CountFeedback {
    current: i32,
}

impl RosMessage for CountGoal {
    const PACKAGE: &'static str = "convoi_test";
    const NAME: &'static str = "Count_Goal";
    const DEFINITION: &'static str = "int32 target";
}
impl RosMessage for CountResult {
    const PACKAGE: &'static str = "convoi_test";
    const NAME: &'static str = "Count_Result";
    const DEFINITION: &'static str = "int32 reached\nstring message";
}
impl RosMessage for CountFeedback {
    const PACKAGE: &'static str = "convoi_test";
    const NAME: &'static str = "Count_Feedback";
    const DEFINITION: &'static str = "int32 current";
}

struct Count;
impl RosAction for Count {
    const PACKAGE: &'static str = "convoi_test";
    const NAME: &'static str = "Count";
    type Goal = CountGoal;
    type Result = CountResult;
    type Feedback = CountFeedback;
}

type Client = ActionClient<Wire<CountGoal>, Wire<CountResult>, Wire<CountFeedback>>;

/// Every wait of these tests is bounded by this (generous: a busy 2-core machine).
const WAIT: Duration = Duration::from_secs(30);

fn loopback() -> IpAddr {
    IpAddr::V4(Ipv4Addr::LOCALHOST)
}

/// A domain of its own for test `index` (0..8), apart from the daemon's
/// tests (150 and up) and from another run of these tests.
fn domain(index: u16) -> u16 {
    assert!(index < 8);
    110 + (std::process::id() % 4) as u16 * 8 + index
}

struct Peers {
    rt: tokio::runtime::Runtime,
    server: ActionServer<Count>,
    _server_node: RosNode,
    client: Client,
    _client_node: Node,
    client_context: Context,
}

/// A server of `/name` (rejecting negative targets) with its request loop
/// running, and a ros2-client action client matched to it.
fn peers(index: u16, name: &str) -> Peers {
    peers_with(index, name, ActionServerOptions::default())
}

/// [`peers`] with server `options`.
fn peers_with(index: u16, name: &str, options: ActionServerOptions) -> Peers {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let d = domain(index);
    let mut server_node = RosNode::new(&NodeConfig {
        domain_id: d,
        namespace: "/".into(),
        name: "count_server".into(),
        interfaces: vec![loopback()],
    })
    .unwrap();
    let spinner = server_node.spinner().unwrap();
    rt.spawn(spinner.spin());
    let server = server_node
        .action_server_with::<Count>(name, options, |goal: &CountGoal| {
            if goal.target < 0 {
                Err(format!("cannot count to {}", goal.target))
            } else {
                Ok(())
            }
        })
        .unwrap();
    server.spawn(rt.handle()).unwrap();
    assert!(server.spawn(rt.handle()).is_err(), "one loop only");

    let participant = DomainParticipantBuilder::new(d)
        .with_only_networks([loopback()])
        .build()
        .unwrap();
    let context = Context::from_domain_participant(participant).unwrap();
    let mut client_node = context
        .new_node(
            NodeName::new("/", "count_client").unwrap(),
            NodeOptions::new().enable_rosout(false),
        )
        .unwrap();
    let spinner = client_node.spinner().unwrap();
    rt.spawn(spinner.spin());
    let reliable = |depth| {
        QosProfile::subscription_default()
            .reliability(Reliability::Reliable {
                when_full: WhenFull::Wait(Duration::from_millis(100)),
            })
            .history(History::KeepLast { depth })
    };
    let client: Client = client_node
        .create_action_client(
            ServiceMapping::Enhanced,
            &Name::parse(&format!("/{name}")).unwrap(),
            &ActionTypeName::new("convoi_test", "Count"),
            ActionClientQosPolicies {
                goal_service: reliable(10),
                result_service: reliable(10),
                cancel_service: reliable(10),
                feedback_subscription: reliable(10),
                status_subscription: reliable(1).durability(Durability::TransientLocal),
            },
        )
        .unwrap();
    rt.block_on(async {
        timeout(WAIT, async {
            client.goal_client().wait_for_service(&client_node).await;
            client.cancel_client().wait_for_service(&client_node).await;
            client.result_client().wait_for_service(&client_node).await;
        })
        .await
        .expect("the client finds the server");
        // The server's reply writers match the client's readers about then too.
        sleep(Duration::from_secs(1)).await;
    });
    Peers {
        rt,
        server,
        _server_node: server_node,
        client,
        _client_node: client_node,
        client_context: context,
    }
}

fn goal_id(uuid: UUID) -> GoalId {
    GoalId(uuid.uuid.into_bytes())
}

/// The next event of the server (the daemon's poll, every 20 ms).
async fn next_event(server: &ActionServer<Count>) -> ActionEvent<CountGoal> {
    timeout(WAIT, async {
        loop {
            if let Some(e) = server.poll_event() {
                return e;
            }
            sleep(Duration::from_millis(20)).await;
        }
    })
    .await
    .expect("an event")
}

/// Waits until the status array shows `uuid` as `want`.
async fn status_shows(client: &Client, uuid: UUID, want: GoalStatusEnum) {
    let stream = client.status_stream(uuid);
    futures::pin_mut!(stream);
    timeout(WAIT, async {
        loop {
            match stream.next().await {
                Some(Ok(s)) if s.status == want => return,
                Some(_) => {}
                None => panic!("status stream ended"),
            }
        }
    })
    .await
    .unwrap_or_else(|_| panic!("status {want:?} never seen"));
}

async fn send_goal(client: &Client, target: i32) -> (UUID, bool) {
    let (id, response) = timeout(WAIT, client.async_send_goal(Wire(CountGoal { target })))
        .await
        .expect("goal answered in time")
        .expect("goal answered");
    (id, response.accepted)
}

#[test]
fn accepted_goal_gets_feedback_and_its_result_before_and_after_the_end() {
    let p = peers(0, "count_succeed");
    p.rt.block_on(async {
        let (uuid, accepted) = send_goal(&p.client, 3).await;
        assert!(accepted);
        let id = goal_id(uuid);
        assert_eq!(
            next_event(&p.server).await,
            ActionEvent::NewGoal {
                id,
                goal: CountGoal { target: 3 }
            }
        );
        assert_eq!(p.server.state(id), Some(GoalState::Executing));
        status_shows(&p.client, uuid, GoalStatusEnum::Executing).await;

        // The result is asked for right after acceptance, and waits.
        let result = p.client.async_request_result(uuid);
        futures::pin_mut!(result);
        assert!(
            timeout(Duration::from_millis(500), &mut result)
                .await
                .is_err(),
            "no result before the goal ends"
        );

        // Feedback (volatile: published until the client has seen one).
        let feedback = p.client.feedback_stream(uuid);
        futures::pin_mut!(feedback);
        let got = timeout(WAIT, async {
            loop {
                p.server.feedback(id, CountFeedback { current: 2 }).unwrap();
                if let Ok(Some(Ok(f))) = timeout(Duration::from_millis(200), feedback.next()).await
                {
                    return f;
                }
            }
        })
        .await
        .expect("feedback arrives");
        assert_eq!(got, Wire(CountFeedback { current: 2 }));

        let done = CountResult {
            reached: 3,
            message: "done".into(),
        };
        p.server.succeed(id, done.clone()).unwrap();
        let (status, result) = timeout(WAIT, result).await.unwrap().unwrap();
        assert_eq!(
            (status, result),
            (GoalStatusEnum::Succeeded, Wire(done.clone()))
        );
        status_shows(&p.client, uuid, GoalStatusEnum::Succeeded).await;

        // Asked for after the end: kept.
        let late = timeout(WAIT, p.client.async_request_result(uuid))
            .await
            .unwrap()
            .unwrap();
        assert_eq!(late, (GoalStatusEnum::Succeeded, Wire(done)));
        // An unknown goal: STATUS_UNKNOWN at once.
        let unknown = timeout(WAIT, p.client.async_request_result(UUID::new_random()))
            .await
            .unwrap()
            .unwrap();
        assert_eq!(
            unknown,
            (GoalStatusEnum::Unknown, Wire(CountResult::default()))
        );

        // Commands on an ended goal are refused.
        assert!(p.server.feedback(id, CountFeedback { current: 4 }).is_err());
        assert!(p.server.abort(id, CountResult::default()).is_err());
        assert_eq!(p.server.counters().dds_errors, 0);
    });
}

#[test]
fn the_server_can_move_to_the_daemons_goal_manager_thread() {
    fn send_sync<T: Send + Sync + 'static>() {}
    send_sync::<ActionServer<Count>>();
    send_sync::<ActionEvent<CountGoal>>();
}

#[test]
fn a_goal_the_decider_refuses_is_rejected() {
    let p = peers(1, "count_reject");
    p.rt.block_on(async {
        let (uuid, accepted) = send_goal(&p.client, -1).await;
        assert!(!accepted);
        let (_, accepted) = send_goal(&p.client, 1).await;
        assert!(accepted);
        // Only the accepted goal reaches the daemon.
        match next_event(&p.server).await {
            ActionEvent::NewGoal { goal, .. } => assert_eq!(goal.target, 1),
            other => panic!("{other:?}"),
        }
        assert!(p.server.poll_event().is_none());
        assert_eq!(p.server.state(goal_id(uuid)), None);
    });
}

#[test]
fn a_canceled_goal_ends_canceled_and_cancel_errors_say_why() {
    let p = peers(2, "count_cancel");
    p.rt.block_on(async {
        let (uuid, accepted) = send_goal(&p.client, 5).await;
        assert!(accepted);
        let id = goal_id(uuid);
        assert!(matches!(
            next_event(&p.server).await,
            ActionEvent::NewGoal { .. }
        ));
        let result = p.client.async_request_result(uuid);
        futures::pin_mut!(result);
        assert!(
            timeout(Duration::from_millis(200), &mut result)
                .await
                .is_err()
        );

        let cancel = timeout(WAIT, p.client.async_cancel_goal(uuid, Time::ZERO))
            .await
            .unwrap()
            .unwrap();
        assert_eq!(cancel.return_code, CancelGoalResponseEnum::None);
        assert_eq!(cancel.goals_canceling.len(), 1);
        assert_eq!(cancel.goals_canceling[0].goal_id, uuid);
        assert_eq!(
            next_event(&p.server).await,
            ActionEvent::CancelRequested { id }
        );
        assert_eq!(p.server.state(id), Some(GoalState::Canceling));
        status_shows(&p.client, uuid, GoalStatusEnum::Canceling).await;

        let partial = CountResult {
            reached: 2,
            message: "canceled".into(),
        };
        p.server.canceled(id, partial.clone()).unwrap();
        let (status, got) = timeout(WAIT, result).await.unwrap().unwrap();
        assert_eq!((status, got), (GoalStatusEnum::Canceled, Wire(partial)));
        status_shows(&p.client, uuid, GoalStatusEnum::Canceled).await;

        let again = timeout(WAIT, p.client.async_cancel_goal(uuid, Time::ZERO))
            .await
            .unwrap()
            .unwrap();
        assert_eq!(again.return_code, CancelGoalResponseEnum::GoalTerminated);
        assert!(again.goals_canceling.is_empty());
        let unknown = timeout(
            WAIT,
            p.client.async_cancel_goal(UUID::new_random(), Time::ZERO),
        )
        .await
        .unwrap()
        .unwrap();
        assert_eq!(unknown.return_code, CancelGoalResponseEnum::UnknownGoal);
        assert!(p.server.poll_event().is_none());

        // `canceled` needs a cancel request first (rcl's state machine).
        let (uuid, _) = send_goal(&p.client, 1).await;
        assert!(matches!(
            next_event(&p.server).await,
            ActionEvent::NewGoal { .. }
        ));
        assert!(
            p.server
                .canceled(goal_id(uuid), CountResult::default())
                .is_err()
        );
        p.server
            .abort(goal_id(uuid), CountResult::default())
            .unwrap();
    });
}

#[test]
fn a_preempted_goal_is_aborted_as_nav2_does_and_the_new_one_succeeds() {
    let p = peers(3, "count_preempt");
    p.rt.block_on(async {
        let (first, _) = send_goal(&p.client, 10).await;
        assert!(matches!(
            next_event(&p.server).await,
            ActionEvent::NewGoal { .. }
        ));
        let first_result = p.client.async_request_result(first);
        futures::pin_mut!(first_result);
        assert!(
            timeout(Duration::from_millis(200), &mut first_result)
                .await
                .is_err()
        );

        let (second, accepted) = send_goal(&p.client, 20).await;
        assert!(accepted, "a new goal preempts, it is not rejected");
        let ActionEvent::NewGoal { id, goal } = next_event(&p.server).await else {
            panic!("a new goal")
        };
        assert_eq!((id, goal.target), (goal_id(second), 20));
        assert_eq!(
            p.server.active_goals(),
            vec![goal_id(first), goal_id(second)]
        );
        // The daemon preempts: the old goal aborts with an empty result
        // (nav2_util::SimpleActionServer::accept_pending_goal).
        p.server
            .abort(goal_id(first), CountResult::default())
            .unwrap();
        let (status, result) = timeout(WAIT, first_result).await.unwrap().unwrap();
        assert_eq!(
            (status, result),
            (GoalStatusEnum::Aborted, Wire(CountResult::default()))
        );

        let done = CountResult {
            reached: 20,
            message: String::new(),
        };
        p.server.succeed(goal_id(second), done.clone()).unwrap();
        let (status, result) = timeout(WAIT, p.client.async_request_result(second))
            .await
            .unwrap()
            .unwrap();
        assert_eq!((status, result), (GoalStatusEnum::Succeeded, Wire(done)));

        // Both stay in the status array until their results expire.
        let stream = p.client.all_statuses_stream();
        futures::pin_mut!(stream);
        let both = timeout(WAIT, async {
            loop {
                if let Some(Ok(a)) = stream.next().await {
                    let list: Vec<_> = a
                        .status_list
                        .iter()
                        .map(|s| (s.goal_info.goal_id, s.status))
                        .collect();
                    if list.len() == 2 && list[1].1 == GoalStatusEnum::Succeeded {
                        return list;
                    }
                }
            }
        })
        .await
        .expect("the final status array");
        assert_eq!(
            both,
            vec![
                (first, GoalStatusEnum::Aborted),
                (second, GoalStatusEnum::Succeeded)
            ]
        );
    });
}

#[test]
fn the_server_names_and_types_its_topics_as_rmw_does() {
    let p = peers(4, "count_names");
    let mut writers: Vec<(String, String, Option<DdsDurability>)> = p
        .client_context
        .domain_participant()
        .discovered_writers()
        .into_iter()
        .map(|w| w.publication_topic_data)
        .filter(|t| t.topic_name.contains("/count_names/"))
        .map(|t| (t.topic_name, t.type_name, t.durability))
        .collect();
    writers.sort();
    let volatile = Some(DdsDurability::Volatile);
    let expected = [
        (
            "rr/count_names/_action/cancel_goalReply",
            "action_msgs::srv::dds_::CancelGoal_Response_",
            volatile,
        ),
        (
            "rr/count_names/_action/get_resultReply",
            "convoi_test::action::dds_::Count_GetResult_Response_",
            volatile,
        ),
        (
            "rr/count_names/_action/send_goalReply",
            "convoi_test::action::dds_::Count_SendGoal_Response_",
            volatile,
        ),
        (
            "rt/count_names/_action/feedback",
            "convoi_test::action::dds_::Count_FeedbackMessage_",
            volatile,
        ),
        (
            "rt/count_names/_action/status",
            "action_msgs::msg::dds_::GoalStatusArray_",
            Some(DdsDurability::TransientLocal),
        ),
    ];
    let expected: Vec<_> = expected
        .iter()
        .map(|(t, ty, d)| (t.to_string(), ty.to_string(), *d))
        .collect();
    assert_eq!(writers, expected);

    let mut readers: Vec<(String, String)> = p
        .client_context
        .domain_participant()
        .discovered_readers()
        .into_iter()
        .map(|r| r.subscription_topic_data)
        .filter(|t| t.topic_name().starts_with("rq/count_names/"))
        .map(|t| (t.topic_name().to_string(), t.type_name().to_string()))
        .collect();
    readers.sort();
    assert_eq!(
        readers,
        vec![
            (
                "rq/count_names/_action/cancel_goalRequest".to_string(),
                "action_msgs::srv::dds_::CancelGoal_Request_".to_string()
            ),
            (
                "rq/count_names/_action/get_resultRequest".to_string(),
                "convoi_test::action::dds_::Count_GetResult_Request_".to_string()
            ),
            (
                "rq/count_names/_action/send_goalRequest".to_string(),
                "convoi_test::action::dds_::Count_SendGoal_Request_".to_string()
            ),
        ]
    );
    assert_eq!(p.server.name(), "/count_names");
}

#[test]
fn a_goal_whose_event_finds_the_queue_full_is_aborted_and_counted() {
    let options = ActionServerOptions {
        event_capacity: 1,
        ..ActionServerOptions::default()
    };
    let p = peers_with(5, "count_full", options);
    p.rt.block_on(async {
        let (first, accepted) = send_goal(&p.client, 1).await;
        assert!(accepted);
        // The daemon has not polled: no room for the second goal's event.
        let (second, accepted) = send_goal(&p.client, 2).await;
        assert!(accepted);
        let (status, result) = timeout(WAIT, p.client.async_request_result(second))
            .await
            .unwrap()
            .unwrap();
        assert_eq!(
            (status, result),
            (GoalStatusEnum::Aborted, Wire(CountResult::default()))
        );
        assert_eq!(p.server.counters().dropped_events, 1);
        assert_eq!(
            p.server.poll_event(),
            Some(ActionEvent::NewGoal {
                id: goal_id(first),
                goal: CountGoal { target: 1 }
            })
        );
        assert!(p.server.poll_event().is_none());
        assert_eq!(p.server.active_goals(), vec![goal_id(first)]);
    });
}

/// `$var`, or a failure saying what to run (a skip with
/// `CONVOI_SKIP_MISSING_TEST_ENV=1`).
fn required_env(var: &str) -> Option<std::path::PathBuf> {
    match std::env::var_os(var) {
        Some(v) if !v.is_empty() => Some(v.into()),
        _ if std::env::var_os("CONVOI_SKIP_MISSING_TEST_ENV").is_some_and(|v| v == "1") => {
            eprintln!("{var} is not set: skipped (CONVOI_SKIP_MISSING_TEST_ENV=1)");
            None
        }
        _ => panic!(
            "{var} is not set: run ./scripts/test-all, or `source scripts/dds-test-env.sh` in \
             the repository root; CONVOI_SKIP_MISSING_TEST_ENV=1 skips instead"
        ),
    }
}

#[test]
fn a_cyclone_dds_client_in_rmw_cyclonedds_format_gets_feedback_statuses_and_results() {
    let (Some(python), Some(peers_dir)) = (
        required_env("CONVOI_DDS_PYTHON"),
        required_env("CONVOI_DDS_PEER_DIR"),
    ) else {
        return;
    };
    let options = ActionServerOptions {
        service_mapping: ServiceMapping::Cyclone,
        ..ActionServerOptions::default()
    };
    let p = peers_with(6, "count_cyclone", options);
    let report =
        std::env::temp_dir().join(format!("convoi-action-cyclone-{}.json", std::process::id()));
    let _ = std::fs::remove_file(&report);
    let cyclone_config = format!("file://{}", peers_dir.join("cyclone-lo.xml").display());
    let mut child = std::process::Command::new(python)
        .env("CYCLONEDDS_URI", cyclone_config)
        .arg(peers_dir.join("action_client.py"))
        .args([
            "--domain",
            &domain(6).to_string(),
            "--action",
            "/count_cyclone",
        ])
        .args(["--target", "3", "--timeout", "30", "--report"])
        .arg(&report)
        .spawn()
        .expect("start the Cyclone client");
    let done = CountResult {
        reached: 3,
        message: "done".into(),
    };
    p.rt.block_on(async {
        let ActionEvent::NewGoal { id, goal } = next_event(&p.server).await else {
            panic!("a new goal")
        };
        assert_eq!(goal.target, 3);
        for current in 1..=20 {
            p.server.feedback(id, CountFeedback { current }).unwrap();
            sleep(Duration::from_millis(100)).await;
        }
        p.server.succeed(id, done.clone()).unwrap();
    });
    let status = (0..600)
        .find_map(|_| match child.try_wait() {
            Ok(Some(s)) => Some(s),
            _ => {
                std::thread::sleep(Duration::from_millis(100));
                None
            }
        })
        .unwrap_or_else(|| {
            let _ = child.kill();
            panic!("the Cyclone client did not end in 60 s")
        });
    let text = std::fs::read_to_string(&report).expect("the client's report");
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    eprintln!("Cyclone client's report: {r}");
    assert!(status.success(), "client failed: {r}");
    assert_eq!(r["matched"], true, "{r}");
    assert_eq!(r["accepted"], true, "{r}");
    let feedback = r["feedback"].as_array().unwrap();
    assert!(!feedback.is_empty(), "{r}");
    assert!(
        feedback
            .iter()
            .all(|f| (1..=20).contains(&f.as_i64().unwrap()))
    );
    let result = serde_json::json!({"status": 4, "reached": 3, "message": "done"});
    // Asked for while executing (answered at the end) and after the end.
    assert_eq!(r["results"], serde_json::json!([result, result]), "{r}");
    let statuses = r["statuses"].as_array().unwrap();
    assert_eq!(statuses.last(), Some(&serde_json::json!(4)), "{r}");
    assert!(statuses.contains(&serde_json::json!(2)), "{r}");
    let _ = std::fs::remove_file(&report);
}
