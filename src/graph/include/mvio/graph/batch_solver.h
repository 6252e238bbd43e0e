#pragma once
/// Batch nonlinear least squares on manifolds: Gauss-Newton and Levenberg-Marquardt over
/// all variables of a FactorGraph, each iteration solving the normal equations
/// (J^T J + lambda D) delta = -J^T r with a sparse Cholesky factorisation (Eigen's
/// SimplicialLDLT, AMD fill-reducing ordering) and retracting x <- retract(x, delta).
#include <string>

#include <mvio/graph/factor_graph.h>

namespace mvio {

enum class SolverTermination {
  kConverged,      ///< relative or absolute cost decrease, or step size, below tolerance
  kMaxIterations,  ///< stopped at max_iterations without converging
  kRankDeficient,  ///< the linear system is singular: a variable is not constrained
  kNonFinite,      ///< a factor returned NaN or infinity
  kNoProgress,     ///< LM could not decrease the cost even with the largest damping
};
const char* toString(SolverTermination t);

struct BatchParams {
  enum class Method { kGaussNewton, kLevenbergMarquardt };
  Method method = Method::kLevenbergMarquardt;
  int max_iterations = 100;
  /// Converged when (cost_before - cost_after) <= relative_tolerance * cost_before ...
  double relative_tolerance = 1e-10;
  /// ... or cost_after <= absolute_tolerance ...
  double absolute_tolerance = 1e-14;
  /// ... or |delta| <= step_tolerance (inf-norm of the tangent step).
  double step_tolerance = 1e-12;
  /// LM damping: starting value, the factor it is multiplied or divided by, the largest.
  /// The damping matrix is diag(J^T J) (Marquardt), with a floor of 1e-9 per entry so an
  /// unconstrained direction is not hidden by zero damping.
  double lambda_initial = 1e-5;
  double lambda_factor = 10.0;
  double lambda_max = 1e10;
  /// A pivot of the LDL^T factorisation below this times the largest is taken as zero
  /// (rank deficiency) in Gauss-Newton, and with the damping removed in LM.
  double rank_tolerance = 1e-12;
};

struct BatchSummary {
  SolverTermination termination = SolverTermination::kMaxIterations;
  int iterations = 0;         ///< accepted steps
  int linear_solves = 0;      ///< factorisations (LM retries included)
  double initial_cost = 0.0;  ///< 0.5 sum ||W r||^2 at the start
  double final_cost = 0.0;
  double final_lambda = 0.0;  ///< LM only
  std::string message;        ///< what happened, naming the variable or factor at fault
  bool usable() const {
    return termination == SolverTermination::kConverged ||
           termination == SolverTermination::kMaxIterations;
  }
  /// A few lines in the manner of a solver report.
  std::string report() const;
};

/// Optimises `values` in place over every variable that a factor touches (variables no
/// factor touches are left as they are). On kRankDeficient or kNonFinite the values are
/// those of the last accepted iterate.
BatchSummary optimize(const FactorGraph& graph, Values& values, const BatchParams& params = {});

}  // namespace mvio
