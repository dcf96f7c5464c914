//! The app's region-of-attraction map computed by a remote worker (the page's web workers; here
//! a stand-in that runs each batch at the next frame): the same cells, the same bits, as the
//! map computed in the frames' time slices.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

use lagrange_lab::dynamics::roa::CellEnd;
use lagrange_lab::dynamics::{ControlMode, SystemKind};
use lagrange_lab::lab::{Action, Lab, Remote, StartOptions, run_job, set_remote};

type Batch = Result<Vec<CellEnd>, String>;

/// Runs what it was sent when asked for anything after (as a worker would between frames).
#[derive(Default)]
struct Worker {
    sent: RefCell<Vec<(u64, String, Vec<usize>)>>,
    done: RefCell<HashMap<u64, Batch>>,
    /// The size of each batch sent.
    batches: Rc<RefCell<Vec<usize>>>,
}

impl Remote for Worker {
    fn send(&self, ticket: u64, job: &str, cells: &[usize]) -> bool {
        self.sent.borrow_mut().push((ticket, job.to_string(), cells.to_vec()));
        self.batches.borrow_mut().push(cells.len());
        true
    }
    fn take(&self, ticket: u64) -> Option<Batch> {
        for (t, job, cells) in self.sent.borrow_mut().drain(..) {
            self.done.borrow_mut().insert(t, run_job(&job, &cells));
        }
        self.done.borrow_mut().remove(&ticket)
    }
    fn forget(&self, ticket: u64) {
        self.done.borrow_mut().remove(&ticket);
    }
    fn capacity(&self) -> usize {
        3
    }
}

/// The robot's map under LQR with |tau| <= 5 N m, 16 x 16 cells: its digest, recovered share,
/// and how many frames it took.
fn robot_map(lab: &mut Lab) -> (u64, f64, usize) {
    let mut control = lab.session().setup().control.clone();
    control.mode = ControlMode::Lqr;
    control.u_max = Some(5.0);
    lab.apply(Action::SetControl(Box::new(control))).unwrap();
    let mut settings = lab.session().map().settings.clone();
    settings.cells = 16;
    lab.apply(Action::SetMapSettings(settings)).unwrap();
    lab.apply(Action::SetMapOn(true)).unwrap();
    for frame in 0..5000 {
        lab.tick(0.016);
        if let Some(map) = lab.session().map().job().and_then(|j| j.map()) {
            return (map.digest, map.recovered_fraction(), frame);
        }
    }
    panic!("the map did not complete: {:?}", lab.session().map().error);
}

#[test]
fn a_map_computed_by_a_remote_worker_is_the_map_computed_here() {
    let start =
        || Lab::new(StartOptions { system: SystemKind::Robot, paused: true, ..StartOptions::default() }).0;
    let (here, share_here, _) = robot_map(&mut start());
    let batches = Rc::new(RefCell::new(Vec::new()));
    set_remote(Some(Box::new(Worker { batches: batches.clone(), ..Worker::default() })));
    let (remote, share_remote, _) = robot_map(&mut start());
    set_remote(None);
    // In batches, a small one first (the coarse pass), then larger ones: 16, 32, 64, 128, 16.
    let sizes = batches.borrow().clone();
    assert_eq!(sizes.iter().sum::<usize>(), 256, "{sizes:?}");
    assert_eq!(sizes[0], 16, "{sizes:?}");
    assert!(sizes.windows(2).take(sizes.len() - 2).all(|w| w[1] >= w[0]), "{sizes:?}");
    assert!(sizes.len() > 1 && sizes.iter().all(|&n| n <= 128), "{sizes:?}");
    assert_eq!(remote, here, "the same runs to the same bits");
    assert_eq!(share_remote, share_here);
    assert!(share_here > 0.0 && share_here < 1.0, "{share_here}");
}

#[test]
fn without_a_working_worker_the_map_is_computed_here() {
    struct Broken;
    impl Remote for Broken {
        fn send(&self, _: u64, _: &str, _: &[usize]) -> bool {
            true
        }
        fn take(&self, _: u64) -> Option<Batch> {
            Some(Err("out of memory".into()))
        }
        fn forget(&self, _: u64) {}
        fn capacity(&self) -> usize {
            1
        }
    }
    // The map starts again here and completes; the failure is kept.
    set_remote(Some(Box::new(Broken)));
    let (mut lab, _) =
        Lab::new(StartOptions { system: SystemKind::Robot, paused: true, ..StartOptions::default() });
    let (_, share, _) = robot_map(&mut lab);
    set_remote(None);
    assert!(share > 0.0 && share < 1.0);
    let failed = lab.session().map().remote_failed.clone().unwrap_or_default();
    assert!(failed.contains("the map's worker failed: out of memory"), "{failed}");
    assert!(lab.session().map().error.is_none());

    // One that takes nothing: the map is computed here after all.
    struct Refusing;
    impl Remote for Refusing {
        fn send(&self, _: u64, _: &str, _: &[usize]) -> bool {
            false
        }
        fn take(&self, _: u64) -> Option<Batch> {
            None
        }
        fn forget(&self, _: u64) {}
        fn capacity(&self) -> usize {
            2
        }
    }
    set_remote(Some(Box::new(Refusing)));
    let (mut lab, _) =
        Lab::new(StartOptions { system: SystemKind::Robot, paused: true, ..StartOptions::default() });
    let (_, share, _) = robot_map(&mut lab);
    set_remote(None);
    assert!(share > 0.0 && share < 1.0);
}
