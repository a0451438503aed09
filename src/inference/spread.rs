//! One estimate's batches spread over several copies of the network: the
//! engine here and [`Helper`]s elsewhere (in the browser, other workers,
//! each on its own core). A helper holds its own copy of the photo and is
//! sent what to cut ([`BatchPlan`]: a few numbers a patch), so that it
//! cuts its patches as well as reading them: cutting is about a third of
//! an estimate's work. Each helper has at most one
//! batch out at a time, so none queues work that another copy could have
//! done, and the engine here reads a batch whenever it would otherwise wait.
//!
//! The patches, their batches and the network are the same whoever reads
//! each batch, so the estimate is the one a single engine gives with the
//! same batch size ([`SPREAD_BATCH`] in the app).

use super::{Engine, ScaleEstimate, now_ms, yield_now};
use crate::estimate::{
    BatchId, BatchPlan, EstimateError, EstimateOptions, Estimator, PredictError, Progress, cut_views, judge,
};
use crate::marker::Detection;
use crate::measure::Roi;
use image::GrayImage;
use std::future::{Future, poll_fn};
use std::ops::ControlFlow;
use std::pin::Pin;
use std::task::{Context, Poll, Waker};

/// The scales of one batch, on their way back from a helper.
pub type Reading = Pin<Box<dyn Future<Output = Result<Vec<f32>, PredictError>>>>;

/// A copy of the network that reads batches elsewhere while the engine
/// here reads others.
pub trait Helper {
    /// Whether it can take a batch now (a helper still starting cannot:
    /// a batch sent to it would wait while the engine here sits idle).
    fn is_ready(&self) -> bool;
    /// Starts cutting the views of `plan` from its copy of the photo being
    /// estimated and reading them; the scales come back in their order.
    fn read(&self, plan: &BatchPlan) -> Reading;
}

/// A batch out with a helper.
struct Out {
    helper: usize,
    plan: BatchPlan,
    reading: Reading,
}

/// Batches a helper may have out at once.
const QUEUED: usize = 2;

/// The batch an estimate spread over copies should use, and the app uses
/// for every estimate, on one worker or many: small, so that no copy is
/// left reading its last batch long after the others are done (50 patches
/// are 7 batches), and the same whatever the number of copies, because the
/// network's arithmetic may round differently in batches of different
/// sizes (its matrix products split their work by size), and the answer must
/// not depend on the pool. A patch costs about the same in a batch of 8 as
/// of 16 (BENCHMARKS.md, "Estimator in the browser": batch 1 costs 4 % more
/// a patch than 16 at 128²).
pub const SPREAD_BATCH: usize = 8;

/// Copies of the network beyond the first that a device with `cores`
/// logical cores and `memory_gib` of memory (as the browser reports it,
/// when it does) should run by default: one per core beyond the first two,
/// at most [`MAX_HELPERS`], and at most one per GiB. Two cores get none:
/// the page and the browser need one of them, and in the app on a 2-core
/// machine two workers were as often slower than one as faster
/// (BENCHMARKS.md, "Helper workers in the app (two cores)"), although
/// they were faster with no page beside them. A helper of the bundled model holds tens of MB; one per GiB
/// keeps a pool of them far from what a low-memory phone can give a tab.
pub fn helpers_for(cores: usize, memory_gib: Option<f64>) -> usize {
    let by_cores = cores.saturating_sub(2).min(MAX_HELPERS);
    match memory_gib {
        Some(gib) if gib.is_finite() && gib >= 0.0 => by_cores.min(gib.floor() as usize),
        _ => by_cores,
    }
}

/// The most helpers a pool starts: four copies of the network in all. A
/// phone's cores beyond four are its slow ones, and every copy costs its
/// start and its memory.
pub const MAX_HELPERS: usize = 3;

/// [`super::estimate`] with `helpers` reading batches beside `engine`.
/// Helpers are used only while the engine runs on the CPU (a GPU is the
/// parallel hardware already). A helper that fails is not asked again, and
/// its batch is read here: the estimate does not depend on any helper.
/// `workers` in the answer counts the copies that read at least one batch.
pub async fn estimate_spread(
    photo: &GrayImage,
    rois: &[Roi],
    markers: &[Detection],
    engine: &mut Engine,
    helpers: &[&dyn Helper],
    options: &EstimateOptions,
    mut on_batch: impl FnMut(Progress) -> ControlFlow<()>,
) -> Result<ScaleEstimate, EstimateError> {
    let started = now_ms();
    let helpers: &[&dyn Helper] = if engine.backend() == super::BackendName::Cpu { helpers } else { &[] };
    let options = engine.options(options);
    let mut estimator = Estimator::new(photo, rois, markers, &options)?;
    let mut idle: Vec<usize> = (0..helpers.len()).flat_map(|h| [h; QUEUED]).rev().collect();
    let mut used = vec![false; helpers.len()];
    let mut out: Vec<Out> = Vec::new();
    let mut read_here = false;
    let mut accept = |estimator: &mut Estimator, id: BatchId, scales: &[f32]| {
        let progress = estimator.accept(id, scales)?;
        if on_batch(progress).is_break() {
            return Err(EstimateError::Cancelled { done: progress.done, total: progress.total });
        }
        Ok(())
    };
    loop {
        hand_out(&mut estimator, helpers, &mut idle, &mut out);
        let finished = match estimator.next_batch() {
            Some(batch) => {
                let scales = engine.predict(&batch.inputs).await?;
                read_here = true;
                accept(&mut estimator, batch.id, &scales)?;
                // Lets the helpers' answers in before the next batch.
                yield_now().await;
                take_finished(&mut out)
            }
            None if out.is_empty() => break,
            None => vec![first_finished(&mut out).await],
        };
        for (done, result) in finished {
            match result {
                Ok(scales) => {
                    used[done.helper] = true;
                    idle.push(done.helper);
                    accept(&mut estimator, done.plan.id, &scales)?;
                }
                // Not asked again; its batch is read here.
                Err(_) => {
                    idle.retain(|&h| h != done.helper);
                    let inputs = cut_views(photo, &done.plan.views, estimator.input_px());
                    let scales = engine.predict(&inputs).await?;
                    read_here = true;
                    accept(&mut estimator, done.plan.id, &scales)?;
                }
            }
        }
    }
    let estimate = estimator.finish()?;
    Ok(ScaleEstimate {
        confidence: judge(&estimate, engine.meta().limits(), options.patches),
        estimate,
        backend: engine.backend(),
        fallback: engine.fallback().map(str::to_owned),
        workers: usize::from(read_here) + used.iter().filter(|u| **u).count(),
        ms: now_ms() - started,
    })
}

/// Gives every free slot of a helper that is ready a batch, while there
/// are batches (`idle` holds a helper once per free slot).
fn hand_out(estimator: &mut Estimator, helpers: &[&dyn Helper], idle: &mut Vec<usize>, out: &mut Vec<Out>) {
    let mut waiting = Vec::new();
    while let Some(helper) = idle.pop() {
        if !helpers[helper].is_ready() {
            waiting.push(helper);
            continue;
        }
        let Some(plan) = estimator.next_plan() else {
            idle.push(helper);
            break;
        };
        let reading = helpers[helper].read(&plan);
        out.push(Out { helper, plan, reading });
    }
    idle.extend(waiting);
}

type Finished = (Out, Result<Vec<f32>, PredictError>);

/// The batches whose scales are back already, without waiting for others.
fn take_finished(out: &mut Vec<Out>) -> Vec<Finished> {
    let mut cx = Context::from_waker(Waker::noop());
    let mut finished = Vec::new();
    while let Poll::Ready(done) = poll_any(out, &mut cx) {
        finished.push(done);
    }
    finished
}

/// The first batch of `out` to come back (`out` must not be empty).
async fn first_finished(out: &mut Vec<Out>) -> Finished {
    poll_fn(|cx| poll_any(out, cx)).await
}

/// Polls every reading out; the first one done leaves `out`.
fn poll_any(out: &mut Vec<Out>, cx: &mut Context<'_>) -> Poll<Finished> {
    for at in 0..out.len() {
        if let Poll::Ready(result) = out[at].reading.as_mut().poll(cx) {
            return Poll::Ready((out.remove(at), result));
        }
    }
    Poll::Pending
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inference::tests::{block_on, photo};
    use std::cell::{Cell, RefCell};
    use std::rc::Rc;

    /// A helper with its own copy of the network whose answers arrive only
    /// after `delay` polls (another worker's message, as the engine sees it).
    struct Copy {
        engine: Rc<RefCell<Engine>>,
        photo: Rc<GrayImage>,
        delay: usize,
        ready: bool,
        fails: bool,
        batches: Rc<Cell<usize>>,
    }

    impl Copy {
        fn new(delay: usize) -> Copy {
            let (engine, photo) = (Rc::new(RefCell::new(engine())), Rc::new(photo()));
            Copy { engine, photo, delay, ready: true, fails: false, batches: Rc::default() }
        }
    }

    thread_local! {
        /// One network for every copy in a test, as every worker loads the
        /// same file: the bundled model, whose patches read differently (a
        /// batch's scales credited to another batch would show).
        static MODEL: Engine = Engine::cpu(
            crate::model_file::read(
                &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("static/models/demo.lise"),
                &burn::tensor::Device::flex(),
            )
            .unwrap(),
        );
    }

    fn engine() -> Engine {
        MODEL.with(|m| {
            Engine::cpu(crate::model_file::LoadedModel {
                net: m.cpu.clone(),
                meta: m.meta.clone(),
                integrity: crate::model_file::Integrity::Verified,
            })
        })
    }

    impl Helper for Copy {
        fn is_ready(&self) -> bool {
            self.ready
        }

        fn read(&self, plan: &BatchPlan) -> Reading {
            let (engine, batches, fails) = (self.engine.clone(), self.batches.clone(), self.fails);
            let inputs = cut_views(&self.photo, &plan.views, engine.borrow().input_px());
            let mut polls = self.delay;
            Box::pin(poll_fn(move |cx| {
                if polls > 0 {
                    polls -= 1;
                    cx.waker().wake_by_ref();
                    return Poll::Pending;
                }
                batches.set(batches.get() + 1);
                if fails {
                    return Poll::Ready(Err(PredictError("the helper stopped".into())));
                }
                let mut engine = engine.borrow_mut();
                let mut read = std::pin::pin!(engine.predict(&inputs));
                match read.as_mut().poll(cx) {
                    Poll::Ready(r) => Poll::Ready(r),
                    Poll::Pending => panic!("a CPU read never waits"),
                }
            }))
        }
    }

    fn options() -> EstimateOptions {
        EstimateOptions { patches: 30, batch: 4, seed: 5, ..Default::default() }
    }

    fn alone() -> ScaleEstimate {
        let mut engine = engine();
        block_on(estimate_spread(&photo(), &[], &[], &mut engine, &[], &options(), |_| ControlFlow::Continue(())))
            .unwrap()
    }

    #[test]
    fn helpers_give_the_answer_of_one_engine_and_share_the_batches() {
        let want = alone();
        assert_eq!(want.workers, 1);
        let first = want.estimate.per_patch[0].px_per_mm;
        assert!(want.estimate.per_patch.iter().any(|p| p.px_per_mm != first), "the patches read alike");
        for delay in [0, 1, 3, 50] {
            let (a, b) = (Copy::new(delay), Copy::new(delay + 1));
            let mut engine = engine();
            let mut seen = Vec::new();
            let got = block_on(estimate_spread(&photo(), &[], &[], &mut engine, &[&a, &b], &options(), |p| {
                seen.push(p.done);
                ControlFlow::Continue(())
            }))
            .unwrap();
            assert_eq!(got.estimate, want.estimate, "helpers answering after {delay} polls");
            // 30 patches in batches of 4.
            assert_eq!(seen.len(), 8);
            assert_eq!(*seen.last().unwrap(), 30);
            assert!(a.batches.get() >= 1, "the first helper read {} batches", a.batches.get());
            assert_eq!(got.workers, 1 + usize::from(a.batches.get() > 0) + usize::from(b.batches.get() > 0));
        }
    }

    #[test]
    fn a_failing_helper_is_dropped_and_its_batch_read_here() {
        let want = alone();
        let mut broken = Copy::new(1);
        broken.fails = true;
        let mut engine = engine();
        let got = block_on(estimate_spread(&photo(), &[], &[], &mut engine, &[&broken], &options(), |_| {
            ControlFlow::Continue(())
        }))
        .unwrap();
        assert_eq!(got.estimate, want.estimate);
        assert_eq!(broken.batches.get(), QUEUED, "asked to fill its queue once, then not again");
        assert_eq!(got.workers, 1);
    }

    #[test]
    fn a_helper_still_starting_gets_no_batch() {
        let mut starting = Copy::new(0);
        starting.ready = false;
        let mut engine = engine();
        let got = block_on(estimate_spread(&photo(), &[], &[], &mut engine, &[&starting], &options(), |_| {
            ControlFlow::Continue(())
        }))
        .unwrap();
        assert_eq!(got.estimate, alone().estimate);
        assert_eq!((starting.batches.get(), got.workers), (0, 1));
    }

    #[test]
    fn cancelling_stops_with_helpers_out() {
        let a = Copy::new(5);
        let mut engine = engine();
        let err =
            block_on(estimate_spread(&photo(), &[], &[], &mut engine, &[&a], &options(), |_| ControlFlow::Break(())))
                .unwrap_err();
        assert!(matches!(err, EstimateError::Cancelled { total: 30, .. }), "{err:?}");
    }

    #[test]
    fn a_helper_per_core_beyond_the_first_two_and_per_gib() {
        assert_eq!(helpers_for(1, None), 0);
        assert_eq!(helpers_for(2, None), 0);
        assert_eq!(helpers_for(3, None), 1);
        assert_eq!(helpers_for(8, Some(8.0)), MAX_HELPERS);
        assert_eq!(helpers_for(8, Some(2.0)), 2);
        assert_eq!(helpers_for(8, Some(0.5)), 0);
        assert_eq!(helpers_for(0, Some(4.0)), 0);
        assert_eq!(helpers_for(6, Some(f64::NAN)), 3);
    }
}
