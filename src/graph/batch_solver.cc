#include <algorithm>
#include <cmath>
#include <map>

#include <fmt/format.h>
#include <Eigen/SparseCholesky>

#include <mvio/graph/batch_solver.h>

namespace mvio {
namespace {

using SparseMatrix = Eigen::SparseMatrix<double>;

// The variables that factors touch, each with its column offset in the linear system.
struct Layout {
  std::vector<Key> keys;
  std::map<Key, int> offset;
  int dim = 0;
};

Layout layoutOf(const FactorGraph& graph, const Values& x) {
  Layout l;
  for (const auto& f : graph.factors()) {
    if (!f) continue;
    for (Key k : f->keys()) l.offset.emplace(k, 0);
  }
  for (auto& [k, off] : l.offset) {
    off = l.dim;
    l.dim += x.dim(k);
    l.keys.push_back(k);
  }
  return l;
}

// Gauss-Newton normal equations H = J^T J, g = J^T r (whitened), assembled by blocks.
struct NormalEquations {
  SparseMatrix H;
  VecX g;
  double cost = 0.0;
};

// Returns false (with a message) if a factor gives a non-finite residual or Jacobian.
bool linearize(const FactorGraph& graph, const Values& x, const Layout& l, NormalEquations* ne,
               std::string* why) {
  std::vector<Eigen::Triplet<double>> triplets;
  ne->g = VecX::Zero(l.dim);
  ne->cost = 0.0;
  std::vector<MatX> J;
  for (std::size_t i = 0; i < graph.factors().size(); ++i) {
    const auto& f = graph.factors()[i];
    if (!f) continue;
    VecX r;
    if (!f->linearizeFinite(x, &r, &J)) {
      *why = fmt::format("factor {} on {} returned a non-finite residual or Jacobian", i,
                         f->keysToString());
      return false;
    }
    ne->cost += 0.5 * r.squaredNorm();
    const auto& keys = f->keys();
    for (std::size_t a = 0; a < keys.size(); ++a) {
      const int oa = l.offset.at(keys[a]);
      ne->g.segment(oa, J[a].cols()) += J[a].transpose() * r;
      for (std::size_t b = 0; b < keys.size(); ++b) {
        const int ob = l.offset.at(keys[b]);
        const MatX block = J[a].transpose() * J[b];
        for (Eigen::Index c = 0; c < block.cols(); ++c) {
          for (Eigen::Index rr = 0; rr < block.rows(); ++rr) {
            if (block(rr, c) != 0.0) triplets.emplace_back(oa + rr, ob + c, block(rr, c));
          }
        }
      }
    }
  }
  ne->H.resize(l.dim, l.dim);
  ne->H.setFromTriplets(triplets.begin(), triplets.end());
  return true;
}

// The variable that owns column `col`.
Key keyOfColumn(const Layout& l, int col) {
  Key owner = l.keys.front();
  for (Key k : l.keys) {
    if (l.offset.at(k) <= col) owner = k;
  }
  return owner;
}

enum class SolveResult { kOk, kSingular };

// Solves (H + damping) delta = -g; on a zero pivot names the variable of that column.
SolveResult solve(const SparseMatrix& H, const VecX& g, const VecX& damping, double rank_tol,
                  const Layout& l, VecX* delta, std::string* why) {
  SparseMatrix A = H;
  for (int i = 0; i < A.rows(); ++i) A.coeffRef(i, i) += damping[i];
  Eigen::SimplicialLDLT<SparseMatrix> ldlt(A);
  const auto report = [&](int permuted_pivot) {
    const int col = ldlt.permutationPinv().indices()(permuted_pivot);
    const Key k = keyOfColumn(l, col);
    *why = fmt::format(
        "the linear system is singular: variable {} (tangent component {}) is not constrained "
        "by the factors (a missing prior or a degenerate factor)",
        keyToString(k), col - l.offset.at(k));
  };
  if (ldlt.info() != Eigen::Success) {
    *why = "sparse LDL^T factorisation failed";
    return SolveResult::kSingular;
  }
  const VecX& D = ldlt.vectorD();
  const double dmax = D.cwiseAbs().maxCoeff();
  for (int i = 0; i < D.size(); ++i) {
    if (!(D[i] > rank_tol * dmax)) {
      report(i);
      return SolveResult::kSingular;
    }
  }
  *delta = ldlt.solve(-g);
  return delta->allFinite() ? SolveResult::kOk : SolveResult::kSingular;
}

Values retracted(const Values& x, const Layout& l, const VecX& delta) {
  Values out = x;
  for (Key k : l.keys) out.retractInPlace(k, delta.segment(l.offset.at(k), x.dim(k)));
  return out;
}

}  // namespace

const char* toString(SolverTermination t) {
  switch (t) {
    case SolverTermination::kConverged:
      return "converged";
    case SolverTermination::kMaxIterations:
      return "maximum iterations reached";
    case SolverTermination::kRankDeficient:
      return "rank deficient";
    case SolverTermination::kNonFinite:
      return "non-finite residual";
    case SolverTermination::kNoProgress:
      return "no progress";
  }
  return "unknown";
}

std::string BatchSummary::report() const {
  return fmt::format(
      "batch solver: {} after {} iterations ({} linear solves)\n"
      "  initial cost {:.6e}\n  final cost   {:.6e}\n{}",
      toString(termination), iterations, linear_solves, initial_cost, final_cost,
      message.empty() ? "" : "  " + message + "\n");
}

BatchSummary optimize(const FactorGraph& graph, Values& values, const BatchParams& p) {
  BatchSummary s;
  const Layout l = layoutOf(graph, values);
  s.initial_cost = s.final_cost = graph.error(values);
  if (l.dim == 0) {
    s.termination = SolverTermination::kConverged;
    s.message = "no variables to optimise";
    return s;
  }
  if (!std::isfinite(s.initial_cost)) {
    NormalEquations ne;
    linearize(graph, values, l, &ne, &s.message);
    s.termination = SolverTermination::kNonFinite;
    return s;
  }
  const bool lm = p.method == BatchParams::Method::kLevenbergMarquardt;
  double lambda = lm ? p.lambda_initial : 0.0;
  NormalEquations ne;
  for (int it = 0; it < p.max_iterations; ++it) {
    if (!linearize(graph, values, l, &ne, &s.message)) {
      s.termination = SolverTermination::kNonFinite;
      return s;
    }
    const VecX diag = ne.H.diagonal();
    bool accepted = false;
    while (!accepted) {
      VecX damping = lm ? (lambda * diag.cwiseMax(1e-9)).eval() : VecX::Zero(l.dim);
      VecX delta;
      ++s.linear_solves;
      const SolveResult res = solve(ne.H, ne.g, damping, p.rank_tolerance, l, &delta, &s.message);
      if (res == SolveResult::kSingular) {
        if (!lm) {
          s.termination = SolverTermination::kRankDeficient;
          return s;
        }
        // With damping the system is regular; a singular one means lambda is too small.
        lambda *= p.lambda_factor;
        if (lambda > p.lambda_max) {
          s.termination = SolverTermination::kRankDeficient;
          return s;
        }
        continue;
      }
      Values candidate = retracted(values, l, delta);
      const double new_cost = graph.error(candidate);
      const double step = delta.cwiseAbs().maxCoeff();
      if (!lm || (std::isfinite(new_cost) && new_cost <= s.final_cost)) {
        if (!std::isfinite(new_cost)) {
          s.termination = SolverTermination::kNonFinite;
          s.message = "the Gauss-Newton step led to a non-finite cost";
          return s;
        }
        const double decrease = s.final_cost - new_cost;
        values = std::move(candidate);
        const double old_cost = s.final_cost;
        s.final_cost = new_cost;
        ++s.iterations;
        accepted = true;
        if (lm) lambda = std::max(lambda / p.lambda_factor, 1e-12);
        if (std::abs(decrease) <= p.relative_tolerance * old_cost ||
            new_cost <= p.absolute_tolerance || step <= p.step_tolerance) {
          // A rank-deficient problem can "converge" under LM damping: check the undamped
          // system once so that the user learns of it.
          if (lm) {
            VecX d0;
            linearize(graph, values, l, &ne, &s.message);
            if (solve(ne.H, ne.g, VecX::Zero(l.dim), p.rank_tolerance, l, &d0, &s.message) ==
                SolveResult::kSingular) {
              s.termination = SolverTermination::kRankDeficient;
              s.final_lambda = lambda;
              return s;
            }
          }
          s.termination = SolverTermination::kConverged;
          s.message.clear();
          s.final_lambda = lambda;
          return s;
        }
      } else {
        lambda *= p.lambda_factor;
        if (lambda > p.lambda_max) {
          s.termination = SolverTermination::kNoProgress;
          s.message =
              fmt::format("no decrease of the cost with damping up to {:.1e}", p.lambda_max);
          s.final_lambda = lambda;
          return s;
        }
      }
    }
  }
  s.termination = SolverTermination::kMaxIterations;
  s.final_lambda = lambda;
  return s;
}

}  // namespace mvio
