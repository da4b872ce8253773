//! The evaluate/commit pattern of the core's observers and compensations, as a trait.
//!
//! An estimator (the paper's observers, VDO, NDO and SMO, and the flight-stack compensations) holds
//! a state `x_{k−1}` and turns an input `u_k` (a measurement, the input applied over the last
//! interval, the interval `dt`) into an output `y_k` (the estimate and every term it was computed
//! from) and the next state `x_k`:
//!
//! ```text
//! (y_k, x_k) = evaluate(x_{k−1}, u_k)        commit(x_k)        update = evaluate, then commit
//! ```
//!
//! [`Estimator::evaluate`] is pure: it reads `&self` and returns the output together with the next
//! state, or an [`Error`](crate::Error) — then nothing was changed. [`Estimator::commit`] installs
//! a
//! state returned by `evaluate` and cannot fail. So a caller that combines several estimators in
//! one
//! tick (the cascade: force observer, battery compensation, hover-thrust estimator, translational
//! law, attitude reference) evaluates all of them first and commits all of them only when every
//! stage succeeded: a tick is all or nothing.
//!
//! Contract of every implementation (tested for each one):
//!
//! * `evaluate` does not change the estimator (it takes `&self`; interior mutability is not used);
//! * `commit(evaluate(u).state)` leaves the same estimator as `update(u)`, and both return the same
//!   output;
//! * an error from `evaluate` or `update` leaves the estimator unchanged;
//! * the output and the committed state are finite whenever `evaluate` returns `Ok`.
//!
//! A new observer implements this trait in its own file under `observer/` (or `compensation/` for
//! a flight-stack compensation) and is chosen in [`CascadeParams`](crate::CascadeParams) by a
//! variant of the choice enum it belongs to.

use crate::error::Result;

/// A component with the evaluate/commit pattern (see the [module](self) docs).
pub trait Estimator {
    /// What one update needs (measurements, the input applied over the interval, `dt`).
    type Input;
    /// Everything one update computed.
    type Output;
    /// What `evaluate` would leave behind: committed by [`Estimator::commit`].
    type State;

    /// The update without committing it: the output and the state it would leave, or the error
    /// (the estimator is unchanged either way).
    fn evaluate(&self, input: &Self::Input) -> Result<(Self::Output, Self::State)>;

    /// Installs a state returned by [`Estimator::evaluate`] (total: cannot fail).
    fn commit(&mut self, state: Self::State);

    /// `evaluate`, then `commit`: one update. On error the estimator is unchanged.
    #[inline]
    fn update(&mut self, input: &Self::Input) -> Result<Self::Output> {
        let (output, state) = self.evaluate(input)?;
        self.commit(state);
        Ok(output)
    }
}

/// Checks of the [`Estimator`] contract, used by the unit tests of every implementation.
#[cfg(test)]
pub(crate) mod contract {
    use super::Estimator;
    use core::fmt::Debug;

    /// Feeds `inputs` one by one and checks, at every step: `evaluate` leaves the estimator
    /// unchanged; `commit(evaluate)` and `update` give the same estimator and output; after the
    /// commit the estimator reports what the output said (`reports`, e.g. `lift_loss()` equals the
    /// output's `lift_loss`: the commit installed the evaluated state); an error leaves it
    /// unchanged. Returns the number of accepted inputs.
    pub(crate) fn check<E>(
        mut estimator: E,
        inputs: impl IntoIterator<Item = E::Input>,
        reports: impl Fn(&E, &E::Output) -> bool,
    ) -> usize
    where
        E: Estimator + Clone + PartialEq + Debug,
        E::Output: PartialEq + Debug,
    {
        let mut accepted = 0;
        for input in inputs {
            let before = estimator.clone();
            let evaluated = estimator.evaluate(&input);
            assert_eq!(estimator, before, "evaluate changed the estimator");
            let mut updated = estimator.clone();
            let output = updated.update(&input);
            match evaluated {
                Ok((out, state)) => {
                    estimator.commit(state);
                    assert!(
                        reports(&estimator, &out),
                        "the committed state disagrees with {out:?}"
                    );
                    assert_eq!(estimator, updated, "commit(evaluate) differs from update");
                    assert_eq!(Some(out), output.ok(), "outputs differ");
                    accepted += 1;
                }
                Err(e) => {
                    extern crate std;
                    // by their text: a NaN value compares unequal to itself
                    assert_eq!(
                        std::format!("{:?}", Err::<E::Output, _>(e)),
                        std::format!("{output:?}"),
                        "errors differ"
                    );
                    assert_eq!(updated, before, "a failed update changed the estimator");
                }
            }
        }
        accepted
    }
}
