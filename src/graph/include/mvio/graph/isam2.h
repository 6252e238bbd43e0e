#pragma once
/// iSAM2: incremental smoothing and mapping with the Bayes tree (Kaess, Johannsson, Roberts,
/// Ila, Leonard, Dellaert, IJRR 2012).
///
/// State: the nonlinear factors, the linearisation point Theta, the cached linearisation of
/// every factor at Theta (information form), the Bayes tree of cliques (each a set of
/// Gaussian conditionals p(F | S) and the cached marginal factor on S its elimination
/// produced), and the current step Delta, so that the estimate is Theta (+) Delta.
///
/// update() follows the paper's steps:
///  1. add the new factors and variables; drop the removed factors;
///  2. fluid relinearisation: every `relinearize_skip` updates, variables whose |Delta_j|
///     exceeds the threshold get Theta_j <- Theta_j (+) Delta_j and their factors are
///     relinearised;
///  3. mark the top: cliques of the affected variables, every clique that contains a
///     relinearised variable, and their ancestors; its other children become orphans;
///  4. gather the cached factors lying wholly in the top and the orphans' marginal factors;
///  5. order the top's variables with CCOLAMD, constrained to eliminate the variables in
///     the order of the updates that added them (the newest last, at the root);
///  6. eliminate them into new cliques (dense Cholesky per variable, merged into supernodal
///     cliques), re-attach the orphans;
///  7. partial back-substitution (wildfire) from the root.
/// A failed update (an unconstrained variable, a non-finite factor) changes nothing and is
/// reported in the result.
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include <mvio/graph/factor_graph.h>

namespace mvio {

struct Isam2Params {
  /// Relinearise variable j when max_i |Delta_j[i]| exceeds this (tangent units: rad for
  /// rotations, m for positions, ...). 0 relinearises every variable that moved.
  double relinearize_threshold = 0.1;
  /// Per-component thresholds for the variables whose key character is listed (e.g. 'x' ->
  /// 3 rotation then 3 position thresholds for poses), replacing the scalar one: rotation
  /// and translation have different units. A variable is relinearised when any component
  /// of Delta exceeds its threshold.
  std::map<char, VecX> relinearize_thresholds;
  /// Check for relinearisation every this many updates (1 = every update).
  int relinearize_skip = 10;
  bool enable_relinearization = true;
  /// Partial back-substitution: descend into a clique only if a variable of its separator
  /// changed by more than this (inf-norm). 0 gives a full back-substitution.
  double wildfire_threshold = 0.001;
  /// A Cholesky pivot whose square is below this fraction of the diagonal it came from is
  /// taken as zero: the variable is not constrained.
  double pivot_tolerance = 1e-12;
  /// Evaluate the nonlinear cost before and after each update (costs O(all factors)).
  bool evaluate_cost = false;
};

enum class Isam2Status { kOk, kRankDeficient, kNonFinite, kInvalidInput };
const char* toString(Isam2Status s);

struct Isam2Result {
  Isam2Status status = Isam2Status::kOk;
  std::string message;  ///< on failure: what went wrong, naming the variable or factor
  std::vector<std::size_t> new_factor_indices;  ///< indices of the factors just added
  int cliques_reeliminated = 0;
  int variables_reeliminated = 0;
  int variables_relinearized = 0;
  std::vector<Key> relinearized_keys;  ///< which variables were relinearised
  int cliques_back_substituted = 0;
  double cost_before = 0.0;  ///< only with Isam2Params::evaluate_cost
  double cost_after = 0.0;
  bool ok() const { return status == Isam2Status::kOk; }
};

class Isam2 {
 public:
  explicit Isam2(const Isam2Params& params = Isam2Params());
  ~Isam2();
  Isam2(const Isam2&) = delete;
  Isam2& operator=(const Isam2&) = delete;

  /// Adds `new_factors` (indices returned in the result, stable thereafter) and the
  /// variables `new_values` (initial estimates), removes the factors at `remove_indices`,
  /// and updates the estimate. Calling it with nothing new performs one more relinearisation
  /// and solve step (useful to iterate to convergence). The existing variables in
  /// `relinearize` are relinearised whatever their thresholds (if their Delta is not zero),
  /// before the new factors are linearised.
  Isam2Result update(const FactorGraph& new_factors = FactorGraph(),
                     const Values& new_values = Values(),
                     const std::vector<std::size_t>& remove_indices = {},
                     const std::vector<Key>& relinearize = {});

  const Isam2Params& params() const { return params_; }
  /// New parameters for the following updates (e.g. a final full relinearisation).
  void setParams(const Isam2Params& params);

  /// Theta (+) Delta for every variable.
  Values calculateEstimate() const;
  /// Theta (+) Delta for one variable.
  template <class T>
  T estimate(Key key) const {
    return Manifold<T>::retract(theta_.at<T>(key), delta(key));
  }
  VecX delta(Key key) const;
  const Values& linearizationPoint() const { return theta_; }
  const FactorGraph& factors() const { return graph_; }

  /// Marginal covariance of one variable in its tangent space at the linearisation point:
  /// the corresponding block of the inverse information matrix. Computed from the root down
  /// the clique path, so it is cheap for the variables of the root (the newest state).
  MatX marginalCovariance(Key key) const;
  /// The joint marginal covariance of several variables (of one tree), blocks in the order
  /// of `keys`, each in its variable's tangent space.
  MatX jointMarginalCovariance(const std::vector<Key>& keys) const;

  std::size_t numCliques() const;
  /// Number of cliques between the variable's clique and its root (0: in the root).
  int cliqueDepth(Key key) const;
  /// The frontal variables of the root clique of `key`'s tree.
  std::vector<Key> rootFrontals(Key key) const;
  std::size_t numVariables() const { return theta_.size(); }

  // Implementation types (defined in isam2.cc).
  /// Delta_j and the update in which back-substitution last changed it by more than the
  /// wildfire threshold. Conditionals point at these entries (stable in the map).
  struct DeltaEntry {
    VecX value;
    int changed_in = -1;
  };
  struct Clique;
  struct HessianFactor;
  struct Elimination;

 private:
  bool linearizeFactor(std::size_t i, std::string* why);
  void markCliquesContaining(Key key, Clique* c, std::vector<Clique*>* out) const;
  void backSubstitute(Isam2Result* result);

  Isam2Params params_;
  FactorGraph graph_;
  std::vector<std::shared_ptr<const HessianFactor>> linear_;      ///< per factor, at Theta
  std::unordered_map<Key, std::vector<std::size_t>> factors_of_;  ///< variable index
  Values theta_;
  std::unordered_map<Key, DeltaEntry> delta_;
  std::vector<std::shared_ptr<Clique>> roots_;
  std::unordered_map<Key, Clique*> clique_of_;  ///< the clique where a variable is frontal
  std::unordered_map<Key, int> added_in_;       ///< the update that added each variable
  int update_count_ = 0;
};

}  // namespace mvio
