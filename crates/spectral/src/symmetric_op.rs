//! faer's matrix-free operator trait for the crate's real symmetric operators: each has a
//! dimension and a block product, and its conjugate product is the product itself.

/// Implements `faer::matrix_free::LinOp<f64>` for `$ty`, a real symmetric operator with
/// `fn apply_block(&self, out: MatMut<f64>, rhs: MatRef<f64>)`, of dimension `$dim` (an
/// expression in `$this`, the operator).
macro_rules! symmetric_lin_op {
    ($ty:ty, |$this:ident| $dim:expr) => {
        impl faer::matrix_free::LinOp<f64> for $ty {
            fn apply_scratch(
                &self,
                _rhs_ncols: usize,
                _par: faer::Par,
            ) -> faer::dyn_stack::StackReq {
                faer::dyn_stack::StackReq::EMPTY
            }

            fn nrows(&self) -> usize {
                let $this = self;
                $dim
            }

            fn ncols(&self) -> usize {
                let $this = self;
                $dim
            }

            fn apply(
                &self,
                out: faer::MatMut<'_, f64>,
                rhs: faer::MatRef<'_, f64>,
                _par: faer::Par,
                _stack: &mut faer::dyn_stack::MemStack,
            ) {
                self.apply_block(out, rhs);
            }

            fn conj_apply(
                &self,
                out: faer::MatMut<'_, f64>,
                rhs: faer::MatRef<'_, f64>,
                _par: faer::Par,
                _stack: &mut faer::dyn_stack::MemStack,
            ) {
                // Real symmetric: the conjugate is the operator itself.
                self.apply_block(out, rhs);
            }
        }
    };
}

pub(crate) use symmetric_lin_op;
