#pragma once
/// Independent references for solver tests: a dense Gauss-Newton with central-difference
/// Jacobians of each factor's whitened residual (no analytic Jacobians, no sparse
/// assembly), and the largest tangent-space difference between two estimates.
#include <algorithm>
#include <map>

#include <mvio/graph/batch_solver.h>
#include <mvio/graph/factor_graph.h>
#include <mvio/graph/isam2.h>

namespace mvio::testing {

inline Values denseGaussNewton(const FactorGraph& g, Values x, int max_iterations = 50) {
  std::map<Key, int> off;
  int n = 0;
  x.forEachKey([&](Key k) {
    off[k] = n;
    n += x.dim(k);
  });
  for (int it = 0; it < max_iterations; ++it) {
    MatX H = MatX::Zero(n, n);
    VecX grad = VecX::Zero(n);
    for (const auto& f : g.factors()) {
      if (!f) continue;
      const VecX r = f->linearize(x);
      std::vector<MatX> J;
      for (Key k : f->keys()) {
        MatX Jk(r.size(), x.dim(k));
        for (int d = 0; d < x.dim(k); ++d) {
          const double h = 1e-6;
          VecX e = VecX::Zero(x.dim(k));
          e[d] = h;
          Values xp = x, xm = x;
          xp.retractInPlace(k, e);
          xm.retractInPlace(k, -e);
          Jk.col(d) = (f->linearize(xp) - f->linearize(xm)) / (2 * h);
        }
        J.push_back(std::move(Jk));
      }
      for (std::size_t a = 0; a < f->keys().size(); ++a) {
        grad.segment(off[f->keys()[a]], J[a].cols()) += J[a].transpose() * r;
        for (std::size_t b = 0; b < f->keys().size(); ++b) {
          H.block(off[f->keys()[a]], off[f->keys()[b]], J[a].cols(), J[b].cols()) +=
              J[a].transpose() * J[b];
        }
      }
    }
    const VecX delta = H.ldlt().solve(-grad);
    for (const auto& [k, o] : off) x.retractInPlace(k, delta.segment(o, x.dim(k)));
    if (delta.cwiseAbs().maxCoeff() < 1e-11) break;
  }
  return x;
}

/// The Gauss-Newton system of every factor linearised at `x`, dense, with the variables'
/// offsets (in key order): H = J^T J, g = -J^T r.
struct DenseSystem {
  std::map<Key, int> offset;
  MatX H;
  VecX g;
};

inline DenseSystem denseSystem(const FactorGraph& g, const Values& x) {
  DenseSystem s;
  int n = 0;
  x.forEachKey([&](Key k) {
    s.offset[k] = n;
    n += x.dim(k);
  });
  s.H = MatX::Zero(n, n);
  s.g = VecX::Zero(n);
  for (const auto& f : g.factors()) {
    if (!f) continue;
    std::vector<MatX> J;
    const VecX r = f->linearize(x, &J);
    for (std::size_t a = 0; a < f->keys().size(); ++a) {
      const int oa = s.offset.at(f->keys()[a]);
      s.g.segment(oa, J[a].cols()) -= J[a].transpose() * r;
      for (std::size_t b = 0; b < f->keys().size(); ++b) {
        s.H.block(oa, s.offset.at(f->keys()[b]), J[a].cols(), J[b].cols()) +=
            J[a].transpose() * J[b];
      }
    }
  }
  return s;
}

/// Batch LM run to the limits of double precision, for "equals the batch optimum" checks.
inline BatchParams tightBatchParams() {
  BatchParams p;
  p.relative_tolerance = 1e-14;
  p.step_tolerance = 1e-13;
  return p;
}

/// iSAM2 as an exact incremental solver: relinearise everything that moved, every update,
/// and back-substitute fully.
inline Isam2Params exactIsam2Params() {
  Isam2Params p;
  p.relinearize_threshold = 0.0;
  p.relinearize_skip = 1;
  p.wildfire_threshold = 0.0;
  return p;
}

/// max over variables and components of |local(a_k, b_k)|.
inline double maxDifference(const Values& a, const Values& b) {
  double m = 0.0;
  a.forEachKey([&](Key k) { m = std::max(m, a.localCoordinates(k, b).cwiseAbs().maxCoeff()); });
  return m;
}

}  // namespace mvio::testing
