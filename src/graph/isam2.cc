#include <algorithm>
#include <cmath>
#include <unordered_set>

#include <fmt/format.h>
#include <Eigen/Cholesky>
#include <Eigen/SparseCore>

extern "C" {
#include <ccolamd.h>
}

#include <mvio/graph/isam2.h>

namespace mvio {

/// A Gaussian factor in information form over `keys`: 0.5 d^T H d - g^T d (+ const),
/// blocks in the order of `keys`.
struct Isam2::HessianFactor {
  std::vector<Key> keys;
  std::vector<int> dims;
  MatX H;  ///< only its lower triangle is read (a marginal's strict upper one is stale)
  VecX g;
};

namespace isam2_detail {

/// p(x | parents): R x + S x_parents = d.
struct Conditional {
  Key key;
  MatX R;                    // dim x dim, upper triangular
  std::vector<Key> parents;  // in elimination order
  std::vector<int> parent_dims;
  MatX S;  // dim x sum(parent_dims)
  VecX d;  // R x + S x_parents = d
  // Set when the conditional enters the tree: where Delta of the variable and of its
  // parents live, so back-substitution needs no look-ups.
  Isam2::DeltaEntry* self = nullptr;
  std::vector<Isam2::DeltaEntry*> parent_entries;
};

}  // namespace isam2_detail
using isam2_detail::Conditional;

struct Isam2::Clique {
  std::vector<Conditional> conditionals;  // frontals in elimination order
  std::vector<Key> separator;             // in elimination order
  Clique* parent = nullptr;
  std::vector<std::shared_ptr<Clique>> children;
  std::shared_ptr<const HessianFactor> marginal;  // on the separator
  bool fresh = false;                             // re-eliminated in the current update
};

namespace {

using HessianFactor = Isam2::HessianFactor;
using Clique = Isam2::Clique;

double infNorm(const VecX& v) { return v.size() ? v.cwiseAbs().maxCoeff() : 0.0; }

// Adds a factor into the lower triangle of H (block rows at or below block columns) and g:
// elimination reads only the lower triangle. The offsets are looked up once per key, and the
// common 6x6 (pose) blocks are added at a fixed size: a structureless factor over n poses
// has n^2 of them, and the top's factors are scattered again at every update.
void scatterLower(const HessianFactor& f, const std::unordered_map<Key, int>& offset, MatX* H,
                  VecX* g) {
  const std::size_t n = f.keys.size();
  std::vector<int> fo(n), ho(n);
  int acc = 0;
  for (std::size_t a = 0; a < n; ++a) {
    fo[a] = acc;
    acc += f.dims[a];
    ho[a] = offset.at(f.keys[a]);
  }
  for (std::size_t a = 0; a < n; ++a) {
    const int da = f.dims[a];
    g->segment(ho[a], da) += f.g.segment(fo[a], da);
    for (std::size_t b = 0; b < n; ++b) {
      if (ho[b] > ho[a]) continue;  // the upper triangle of H
      const int db = f.dims[b];
      // f.H holds its lower triangle: the block (a, b) is there or the transpose of (b, a).
      const bool lower = fo[a] >= fo[b];
      const int r = lower ? fo[a] : fo[b], c = lower ? fo[b] : fo[a];
      if (da == 6 && db == 6) {
        if (lower) {
          H->block<6, 6>(ho[a], ho[b]) += f.H.block<6, 6>(r, c);
        } else {
          H->block<6, 6>(ho[a], ho[b]) += f.H.block<6, 6>(r, c).transpose();
        }
      } else if (lower) {
        H->block(ho[a], ho[b], da, db) += f.H.block(r, c, da, db);
      } else {
        H->block(ho[a], ho[b], da, db) += f.H.block(r, c, db, da).transpose();
      }
    }
  }
}

}  // namespace

/// The result of eliminating the top: the new cliques, not yet in the tree.
struct Isam2::Elimination {
  std::vector<std::shared_ptr<Clique>> roots;
  std::unordered_map<Key, Clique*> clique_of;
  int cliques = 0;
};

const char* toString(Isam2Status s) {
  switch (s) {
    case Isam2Status::kOk:
      return "ok";
    case Isam2Status::kRankDeficient:
      return "rank deficient";
    case Isam2Status::kNonFinite:
      return "non-finite";
    case Isam2Status::kInvalidInput:
      return "invalid input";
  }
  return "unknown";
}

Isam2::Isam2(const Isam2Params& params) : params_(params) {
  MVIO_ASSERT(params_.relinearize_skip >= 1, "relinearize_skip must be >= 1");
}
Isam2::~Isam2() = default;

void Isam2::setParams(const Isam2Params& params) {
  MVIO_ASSERT(params.relinearize_skip >= 1, "relinearize_skip must be >= 1");
  params_ = params;
}

VecX Isam2::delta(Key key) const {
  auto it = delta_.find(key);
  MVIO_ASSERT(it != delta_.end(), "no variable {}", keyToString(key));
  return it->second.value;
}

Values Isam2::calculateEstimate() const {
  Values x = theta_;
  for (const auto& [k, d] : delta_) x.retractInPlace(k, d.value);
  return x;
}

std::size_t Isam2::numCliques() const {
  std::size_t n = 0;
  std::vector<const Clique*> stack;
  for (const auto& r : roots_) stack.push_back(r.get());
  while (!stack.empty()) {
    const Clique* c = stack.back();
    stack.pop_back();
    ++n;
    for (const auto& ch : c->children) stack.push_back(ch.get());
  }
  return n;
}

int Isam2::cliqueDepth(Key key) const {
  auto it = clique_of_.find(key);
  MVIO_ASSERT(it != clique_of_.end(), "no variable {}", keyToString(key));
  int d = 0;
  for (const Clique* c = it->second->parent; c; c = c->parent) ++d;
  return d;
}

std::vector<Key> Isam2::rootFrontals(Key key) const {
  auto it = clique_of_.find(key);
  MVIO_ASSERT(it != clique_of_.end(), "no variable {}", keyToString(key));
  const Clique* c = it->second;
  while (c->parent) c = c->parent;
  std::vector<Key> out;
  for (const auto& cond : c->conditionals) out.push_back(cond.key);
  return out;
}

bool Isam2::linearizeFactor(std::size_t i, std::string* why) {
  const auto& f = graph_.factors()[i];
  auto h = std::make_shared<HessianFactor>();
  // A NaN or infinity anywhere makes the sum non-finite (as would an overflow of the sum,
  // beyond 1e308: not a usable factor either); one add per entry, where allFinite() costs a
  // subtraction and a comparison, on every factor linearised.
  if (!f->linearizeHessian(theta_, &h->H, &h->g) || !std::isfinite(h->H.sum()) ||
      !std::isfinite(h->g.sum())) {
    *why = fmt::format("factor {} on {} is not finite at the linearisation point", i,
                       f->keysToString());
    return false;
  }
  h->keys = f->keys();
  for (Key k : h->keys) h->dims.push_back(theta_.dim(k));
  linear_[i] = std::move(h);
  return true;
}

// The cliques that contain `key` (frontal or separator) form a subtree rooted at the clique
// where it is frontal (running intersection): walk down it.
void Isam2::markCliquesContaining(Key key, Clique* c, std::vector<Clique*>* out) const {
  out->push_back(c);
  for (const auto& ch : c->children) {
    if (std::find(ch->separator.begin(), ch->separator.end(), key) != ch->separator.end()) {
      markCliquesContaining(key, ch.get(), out);
    }
  }
}

namespace {

// CCOLAMD on the variable-factor incidence of the top, constrained by `group`: variables of
// a lower group are eliminated first, and CCOLAMD reduces fill within each group. iSAM2
// passes the update in which each variable was added, so the newest variables come last
// (at the root) and an old variable never ends up above newer ones: the path from the
// variables a new factor touches to the root stays short and the top small.
std::vector<Key> constrainedOrdering(const std::vector<Key>& vars,
                                     const std::vector<std::shared_ptr<const HessianFactor>>& fs,
                                     const std::unordered_map<Key, int>& group) {
  const int n_col = static_cast<int>(vars.size());
  if (n_col <= 1) return vars;
  std::unordered_map<Key, int> col;
  for (int c = 0; c < n_col; ++c) col[vars[c]] = c;
  std::vector<std::vector<int>> rows(n_col);
  int nnz = 0;
  for (std::size_t r = 0; r < fs.size(); ++r) {
    for (Key k : fs[r]->keys) {
      rows[col.at(k)].push_back(static_cast<int>(r));
      ++nnz;
    }
  }
  const int n_row = static_cast<int>(fs.size());
  const std::size_t alen = ccolamd_recommended(nnz, n_row, n_col);
  std::vector<int> A(std::max<std::size_t>(alen, 1)), p(n_col + 1), cmember(n_col);
  int at = 0;
  for (int c = 0; c < n_col; ++c) {
    p[c] = at;
    for (int r : rows[c]) A[at++] = r;
  }
  {
    // Compress the groups to 0..m-1, as CCOLAMD wants.
    std::vector<int> g;
    for (Key k : vars) g.push_back(group.at(k));
    std::vector<int> sorted = g;
    std::sort(sorted.begin(), sorted.end());
    sorted.erase(std::unique(sorted.begin(), sorted.end()), sorted.end());
    for (int c = 0; c < n_col; ++c) {
      cmember[c] =
          static_cast<int>(std::lower_bound(sorted.begin(), sorted.end(), g[c]) - sorted.begin());
    }
  }
  p[n_col] = at;
  double knobs[CCOLAMD_KNOBS];
  int stats[CCOLAMD_STATS];
  ccolamd_set_defaults(knobs);
  if (!ccolamd(n_row, n_col, static_cast<int>(A.size()), A.data(), p.data(), knobs, stats,
               cmember.data())) {
    // Not expected; fall back to the group order.
    std::vector<Key> out = vars;
    std::stable_sort(out.begin(), out.end(),
                     [&](Key a, Key b) { return group.at(a) < group.at(b); });
    return out;
  }
  std::vector<Key> out(n_col);
  for (int k = 0; k < n_col; ++k) out[k] = vars[p[k]];
  return out;
}

struct EliminationInput {
  const std::vector<Key>* order;
  const std::unordered_map<Key, int>* dim;
  const std::vector<std::shared_ptr<const HessianFactor>>* factors;
  double pivot_tolerance;
};

}  // namespace

// Bucket elimination in `order`, then assembly of the conditionals into cliques (a variable
// joins its parent's clique when its separator is exactly that clique's variables).
static bool eliminate(const EliminationInput& in, Isam2::Elimination* out, std::string* why,
                      std::unordered_map<Key, int>* position);

Isam2Result Isam2::update(const FactorGraph& new_factors, const Values& new_values,
                          const std::vector<std::size_t>& remove_indices,
                          const std::vector<Key>& relinearize) {
  Isam2Result result;
  const auto fail = [&](Isam2Status s, std::string msg) {
    result.status = s;
    result.message = std::move(msg);
    result.new_factor_indices.clear();
    result.variables_relinearized = 0;
    result.relinearized_keys.clear();
    return result;
  };

  // ---- 0. Validate the input before touching anything.
  std::vector<Key> new_keys;
  new_values.forEachKey([&](Key k) { new_keys.push_back(k); });
  for (Key k : new_keys) {
    if (theta_.exists(k)) {
      return fail(Isam2Status::kInvalidInput,
                  fmt::format("variable {} already exists", keyToString(k)));
    }
  }
  for (const auto& f : new_factors.factors()) {
    if (!f) continue;
    for (Key k : f->keys()) {
      if (!theta_.exists(k) && !new_values.exists(k)) {
        return fail(
            Isam2Status::kInvalidInput,
            fmt::format("a new factor refers to variable {}, which has no value", keyToString(k)));
      }
    }
  }
  std::unordered_set<std::size_t> removed;
  for (std::size_t i : remove_indices) {
    if (i >= graph_.size() || !graph_.factors()[i] || !removed.insert(i).second) {
      return fail(Isam2Status::kInvalidInput, fmt::format("no factor {} to remove", i));
    }
  }
  if (params_.evaluate_cost) result.cost_before = graph_.error(calculateEstimate());

  // ---- 1-2. Tentative changes, logged so that a failure can undo them.
  const std::size_t old_num_factors = graph_.size();
  std::vector<std::pair<Key, VecX>> relinearized;  // key and its delta before
  Values old_theta;
  std::vector<std::pair<std::size_t, std::shared_ptr<const HessianFactor>>> old_linear;
  const auto rollback = [&] {
    for (const auto& [k, d] : relinearized) {
      theta_.copyEntry(k, old_theta);
      delta_[k].value = d;
    }
    for (auto it = old_linear.rbegin(); it != old_linear.rend(); ++it)
      linear_[it->first] = it->second;
    for (Key k : new_keys) {
      theta_.erase(k);
      delta_.erase(k);
      added_in_.erase(k);
    }
    --update_count_;
    graph_.truncate(old_num_factors);
    linear_.resize(old_num_factors);
  };

  theta_.insertAll(new_values);
  for (Key k : new_keys) {
    delta_[k].value = VecX::Zero(theta_.dim(k));
    added_in_[k] = update_count_ + 1;
  }
  for (const auto& f : new_factors.factors()) {
    if (!f) continue;
    result.new_factor_indices.push_back(graph_.add(f));
    linear_.push_back(nullptr);
  }

  ++update_count_;
  std::unordered_set<Key> relin_keys;
  if (params_.enable_relinearization && update_count_ % params_.relinearize_skip == 0) {
    for (const auto& [k, d] : delta_) {
      auto per = params_.relinearize_thresholds.find(symbolChr(k));
      if (per != params_.relinearize_thresholds.end() && per->second.size() == d.value.size()) {
        if ((d.value.cwiseAbs().array() > per->second.array()).any()) relin_keys.insert(k);
        continue;
      }
      const double n = infNorm(d.value);
      if (n > params_.relinearize_threshold || (params_.relinearize_threshold == 0.0 && n > 0.0)) {
        relin_keys.insert(k);
      }
    }
  }
  for (Key k : relinearize) {  // asked for by the caller, whatever the thresholds
    const auto it = delta_.find(k);
    if (it != delta_.end() && !it->second.value.isZero(0.0)) relin_keys.insert(k);
  }
  for (Key k : relin_keys) {
    old_theta.copyEntry(k, theta_);
    VecX& d = delta_.at(k).value;
    relinearized.emplace_back(k, d);
    theta_.retractInPlace(k, d);
    d.setZero();
  }
  result.variables_relinearized = static_cast<int>(relin_keys.size());
  result.relinearized_keys.assign(relin_keys.begin(), relin_keys.end());
  std::sort(result.relinearized_keys.begin(), result.relinearized_keys.end());
  {
    std::unordered_set<std::size_t> relin_factors;
    for (Key k : relin_keys) {
      auto it = factors_of_.find(k);
      if (it == factors_of_.end()) continue;
      for (std::size_t i : it->second) {
        if (!removed.count(i)) relin_factors.insert(i);
      }
    }
    std::string why;
    for (std::size_t i : relin_factors) {
      old_linear.emplace_back(i, linear_[i]);
      if (!linearizeFactor(i, &why)) {
        rollback();
        return fail(Isam2Status::kNonFinite, why);
      }
    }
    for (std::size_t i : result.new_factor_indices) {
      if (!linearizeFactor(i, &why)) {
        rollback();
        return fail(Isam2Status::kNonFinite, why);
      }
    }
  }

  // ---- 3. The top of the tree: affected cliques, cliques holding relinearised variables,
  // and their ancestors.
  std::unordered_set<Key> affected;
  for (std::size_t i : result.new_factor_indices) {
    for (Key k : graph_.factors()[i]->keys()) affected.insert(k);
  }
  for (std::size_t i : removed) {
    for (Key k : graph_.factors()[i]->keys()) affected.insert(k);
  }
  std::unordered_set<Clique*> top;
  const auto markUp = [&](Clique* c) {
    while (c && top.insert(c).second) c = c->parent;
  };
  for (Key k : affected) {
    auto it = clique_of_.find(k);
    if (it != clique_of_.end()) markUp(it->second);
  }
  for (Key k : relin_keys) {
    auto it = clique_of_.find(k);
    if (it == clique_of_.end()) continue;
    std::vector<Clique*> containing;
    markCliquesContaining(k, it->second, &containing);
    for (Clique* c : containing) markUp(c);
  }
  std::vector<Key> top_vars(new_keys);
  std::vector<std::shared_ptr<Clique>> orphans;
  for (Clique* c : top) {
    for (const auto& cond : c->conditionals) top_vars.push_back(cond.key);
    for (const auto& ch : c->children) {
      if (!top.count(ch.get())) orphans.push_back(ch);
    }
  }
  // Deterministic: the top's cliques come from a hash set of pointers, so sort.
  std::sort(top_vars.begin(), top_vars.end());
  std::sort(orphans.begin(), orphans.end(), [](const auto& a, const auto& b) {
    return a->conditionals.front().key < b->conditionals.front().key;
  });
  const std::unordered_set<Key> is_top(top_vars.begin(), top_vars.end());

  // ---- 4. Factors of the top: cached linear factors lying wholly in it, and the orphans'
  // marginals (which already summarise every factor that reaches into an orphan).
  std::vector<std::shared_ptr<const HessianFactor>> gathered;
  {
    std::unordered_set<std::size_t> seen;
    const auto consider = [&](std::size_t i) {
      if (removed.count(i) || !seen.insert(i).second) return;
      for (Key k : graph_.factors()[i]->keys()) {
        if (!is_top.count(k)) return;
      }
      gathered.push_back(linear_[i]);
    };
    for (Key k : top_vars) {
      auto it = factors_of_.find(k);
      if (it == factors_of_.end()) continue;
      for (std::size_t i : it->second) consider(i);
    }
    for (std::size_t i : result.new_factor_indices) consider(i);
    for (const auto& o : orphans) gathered.push_back(o->marginal);
  }

  // ---- 5-6. Constrained ordering (newest last) and elimination into new cliques.
  const std::vector<Key> order = constrainedOrdering(top_vars, gathered, added_in_);
  std::unordered_map<Key, int> dim;
  for (Key k : top_vars) dim[k] = theta_.dim(k);
  Elimination elim;
  std::unordered_map<Key, int> position;
  std::string why;
  if (!top_vars.empty() &&
      !eliminate({&order, &dim, &gathered, params_.pivot_tolerance}, &elim, &why, &position)) {
    rollback();
    return fail(why.find("not finite") != std::string::npos ? Isam2Status::kNonFinite
                                                            : Isam2Status::kRankDeficient,
                why);
  }

  // ---- Commit: removals, the variable index, the new top in place of the old one.
  for (std::size_t i : removed) {
    for (Key k : graph_.factors()[i]->keys()) {
      auto& v = factors_of_[k];
      v.erase(std::remove(v.begin(), v.end(), i), v.end());
    }
    graph_.remove(i);
    linear_[i].reset();
  }
  for (std::size_t i : result.new_factor_indices) {
    for (Key k : graph_.factors()[i]->keys()) factors_of_[k].push_back(i);
  }
  std::vector<std::shared_ptr<Clique>> roots;
  for (auto& r : roots_) {
    if (!top.count(r.get())) roots.push_back(std::move(r));
  }
  roots_ = std::move(roots);  // the old top is destroyed here (orphans are held)
  for (auto& r : elim.roots) roots_.push_back(r);
  for (const auto& [k, c] : elim.clique_of) {
    clique_of_[k] = c;
    for (auto& cond : c->conditionals) {
      if (cond.key != k) continue;
      cond.self = &delta_.at(k);
      cond.parent_entries.clear();
      for (Key p : cond.parents) cond.parent_entries.push_back(&delta_.at(p));
    }
  }
  for (auto& o : orphans) {
    Key first = o->separator.front();
    for (Key k : o->separator) {
      if (position.at(k) < position.at(first)) first = k;
    }
    Clique* parent = clique_of_.at(first);
    o->parent = parent;
    parent->children.push_back(o);
  }
  result.cliques_reeliminated = elim.cliques;
  result.variables_reeliminated = static_cast<int>(top_vars.size());

  // ---- 7. Partial back-substitution.
  backSubstitute(&result);
  if (params_.evaluate_cost) result.cost_after = graph_.error(calculateEstimate());
  return result;
}

namespace {

// Solves R x = d - S x_parents for one conditional into `x` (any Eigen vector type).
template <class Vec>
void solveConditional(const Conditional& c, Vec& x) {
  x = c.d;
  int col = 0;
  for (std::size_t p = 0; p < c.parent_entries.size(); ++p) {
    const int pd = c.parent_dims[p];
    x.noalias() -= c.S.middleCols(col, pd) * c.parent_entries[p]->value;
    col += pd;
  }
  c.R.triangularView<Eigen::Upper>().solveInPlace(x);
}

}  // namespace

void Isam2::backSubstitute(Isam2Result* result) {
  const double thr = params_.wildfire_threshold;
  const int now = update_count_;
  std::vector<Clique*> stack;
  for (const auto& r : roots_) stack.push_back(r.get());
  // Small variables (the usual case) are solved in a stack buffer: no allocation.
  using SmallVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 32, 1>;
  SmallVec small;
  VecX large;
  while (!stack.empty()) {
    Clique* c = stack.back();
    stack.pop_back();
    bool need = c->fresh;
    if (!need && !c->conditionals.empty()) {
      // The last conditional's parents are exactly the clique's separator.
      for (const DeltaEntry* e : c->conditionals.back().parent_entries) {
        if (e->changed_in == now) {
          need = true;
          break;
        }
      }
    }
    if (!need) continue;
    c->fresh = false;
    ++result->cliques_back_substituted;
    for (auto it = c->conditionals.rbegin(); it != c->conditionals.rend(); ++it) {
      DeltaEntry& self = *it->self;
      double change;
      if (it->R.rows() <= 32) {
        solveConditional(*it, small);
        change = (small - self.value).cwiseAbs().maxCoeff();
        self.value = small;
      } else {
        solveConditional(*it, large);
        change = (large - self.value).cwiseAbs().maxCoeff();
        self.value = large;
      }
      if (change > thr || (thr == 0.0 && change > 0.0)) self.changed_in = now;
    }
    for (const auto& ch : c->children) stack.push_back(ch.get());
  }
}

MatX Isam2::marginalCovariance(Key key) const { return jointMarginalCovariance({key}); }

MatX Isam2::jointMarginalCovariance(const std::vector<Key>& keys) const {
  // The conditionals on the paths from the variables' cliques to the root give the joint
  // density of the paths' variables (the rest integrates out: every clique on a path has its
  // parent on it too), with square-root information R_path (upper triangular in
  // elimination order). Then Sigma = E^T (R^T R)^-1 E = Z^T Z with R^T Z = E: one sparse
  // triangular solve, backward stable, and positive semi-definite by construction. (A
  // recursion of joint covariances from the root down loses about a factor 1.3 of accuracy
  // per clique.)
  MVIO_ASSERT(!keys.empty(), "jointMarginalCovariance of no variable");
  // Cliques in an order where every clique comes before its ancestors (children first, so
  // that R^T is lower triangular): collect each path bottom-up with its depth (one walk to
  // the root gives both the depth and the tree), then sort by decreasing depth.
  std::vector<std::pair<int, const Clique*>> cliques;
  std::unordered_set<const Clique*> on_path;
  const Clique* root = nullptr;
  for (Key key : keys) {
    auto it = clique_of_.find(key);
    MVIO_ASSERT(it != clique_of_.end(), "no variable {}", keyToString(key));
    const Clique* top = it->second;
    int depth = 0;
    for (; top->parent; top = top->parent) ++depth;
    MVIO_ASSERT(!root || root == top, "{} is in another tree than {}: they are independent",
                keyToString(key), keyToString(keys.front()));
    root = top;
    for (const Clique* c = it->second; c && on_path.insert(c).second; c = c->parent, --depth) {
      cliques.emplace_back(depth, c);
    }
  }
  std::stable_sort(cliques.begin(), cliques.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<const Conditional*> conds;
  for (const auto& [depth, c] : cliques) {
    for (const auto& cond : c->conditionals) conds.push_back(&cond);
  }
  std::unordered_map<Key, int> off;
  int n = 0;
  for (const Conditional* c : conds) {
    off[c->key] = n;
    n += static_cast<int>(c->R.rows());
  }
  std::vector<Eigen::Triplet<double>> t;  // entries of R^T (lower triangular)
  for (const Conditional* c : conds) {
    const int o = off.at(c->key);
    const int d = static_cast<int>(c->R.rows());
    for (int j = 0; j < d; ++j) {
      for (int i = 0; i <= j; ++i) t.emplace_back(o + j, o + i, c->R(i, j));
    }
    int col = 0;
    for (std::size_t p = 0; p < c->parents.size(); ++p) {
      const int po = off.at(c->parents[p]);  // parents are on the path (running intersection)
      for (int j = 0; j < c->parent_dims[p]; ++j) {
        for (int i = 0; i < d; ++i) {
          if (c->S(i, col + j) != 0.0) t.emplace_back(po + j, o + i, c->S(i, col + j));
        }
      }
      col += c->parent_dims[p];
    }
  }
  Eigen::SparseMatrix<double> Rt(n, n);
  Rt.setFromTriplets(t.begin(), t.end());
  int dk = 0;
  for (Key key : keys) dk += static_cast<int>(delta_.at(key).value.size());
  MatX Z = MatX::Zero(n, dk);
  int col = 0;
  for (Key key : keys) {
    const int d = static_cast<int>(delta_.at(key).value.size());
    Z.block(off.at(key), col, d, d).setIdentity();
    col += d;
  }
  Rt.triangularView<Eigen::Lower>().solveInPlace(Z);
  return Z.transpose() * Z;
}

static bool eliminate(const EliminationInput& in, Isam2::Elimination* out, std::string* why,
                      std::unordered_map<Key, int>* position) {
  const std::vector<Key>& order = *in.order;
  const int n = static_cast<int>(order.size());
  for (int i = 0; i < n; ++i) (*position)[order[i]] = i;
  const auto& pos = *position;
  std::vector<std::vector<std::shared_ptr<const HessianFactor>>> buckets(n);
  for (const auto& f : *in.factors) {
    int m = n;
    for (Key k : f->keys) m = std::min(m, pos.at(k));
    buckets[m].push_back(f);
  }
  std::vector<Conditional> conds(n);
  std::vector<std::shared_ptr<const HessianFactor>> marg(n);
  // Supernodal: a run of variables that are consecutive both in the elimination order and in
  // the first variable's neighbourhood, and whose own factors bring no new neighbour, is
  // eliminated in one block Cholesky. The conditionals are exactly those of one-at-a-time
  // elimination (the rows of the same Cholesky factor), at one assembly instead of one per
  // variable.
  for (int i = 0; i < n;) {
    const Key v = order[i];
    if (buckets[i].empty()) {
      *why = fmt::format("variable {} is not constrained by any factor", keyToString(v));
      return false;
    }
    std::vector<Key> keys;
    for (const auto& f : buckets[i]) keys.insert(keys.end(), f->keys.begin(), f->keys.end());
    std::sort(keys.begin(), keys.end(), [&](Key a, Key b) { return pos.at(a) < pos.at(b); });
    keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
    std::unordered_map<Key, int> offset;
    int total = 0;
    for (Key k : keys) {
      offset[k] = total;
      total += in.dim->at(k);
    }
    int m = 1;  // frontal variables in this block
    while (i + m < n && m < static_cast<int>(keys.size()) && order[i + m] == keys[m]) {
      bool inside = true;
      for (const auto& f : buckets[i + m]) {
        for (Key k : f->keys) inside = inside && offset.count(k) > 0;
      }
      if (!inside) break;
      ++m;
    }
    MatX H = MatX::Zero(total, total);
    VecX g = VecX::Zero(total);
    for (int j = i; j < i + m; ++j) {
      for (const auto& f : buckets[j]) scatterLower(*f, offset, &H, &g);
      buckets[j].clear();
    }
    const int df = m < static_cast<int>(keys.size()) ? offset.at(keys[m]) : total;
    const int rest = total - df;
    Eigen::LLT<MatX> llt(H.topLeftCorner(df, df));
    bool ok = llt.info() == Eigen::Success && H.topLeftCorner(df, df).allFinite();
    const MatX U = ok ? MatX(llt.matrixU()) : MatX();
    for (int j = 0; j < df && ok; ++j) {
      ok = U(j, j) * U(j, j) > in.pivot_tolerance * std::max(H(j, j), 0.0) && H(j, j) > 0.0;
    }
    if (!ok) {
      // Name the variable: the first frontal whose block fails on its own.
      Key bad = v;
      int comp = 0;
      for (int a = 0; a < m; ++a) {
        const int o = offset.at(keys[a]), d = in.dim->at(keys[a]);
        bool found = false;
        for (int j = o; j < o + d; ++j) {
          if (U.size() == 0 || !(U(j, j) * U(j, j) > in.pivot_tolerance * std::max(H(j, j), 0.0)) ||
              !(H(j, j) > 0.0)) {
            bad = keys[a];
            comp = j - o;
            found = true;
            break;
          }
        }
        if (found) break;
      }
      *why = fmt::format(
          "variable {} (tangent component {}) is not constrained: zero pivot in elimination "
          "(a missing prior or a degenerate factor)",
          keyToString(bad), comp);
      return false;
    }
    // Rows of [U, U^-T H_fs] and U^-T g_f, split per frontal variable.
    // (An empty right-hand side is skipped: Eigen's triangular solve would bind a reference
    // to its null data.)
    const MatX S_all =
        rest > 0 ? MatX(llt.matrixL().solve(H.bottomLeftCorner(rest, df).transpose()))
                 : MatX(df, 0);
    const VecX d_all = llt.matrixL().solve(g.head(df));
    if (!S_all.allFinite() || !d_all.allFinite()) {
      *why = fmt::format("elimination of variable {} is not finite", keyToString(v));
      return false;
    }
    for (int a = 0; a < m; ++a) {
      Conditional& c = conds[i + a];
      const int o = offset.at(keys[a]), d = in.dim->at(keys[a]);
      c.key = keys[a];
      c.R = U.block(o, o, d, d);
      const int later = df - o - d;  // the block's later frontals
      c.S.resize(d, later + rest);
      c.S.leftCols(later) = U.block(o, o + d, d, later);
      // (No block of an empty S_all: its data pointer is null, and offsetting it is undefined.)
      if (rest > 0) c.S.rightCols(rest) = S_all.middleRows(o, d);
      c.d = d_all.segment(o, d);
      for (std::size_t p = static_cast<std::size_t>(a) + 1; p < keys.size(); ++p) {
        c.parents.push_back(keys[p]);
        c.parent_dims.push_back(in.dim->at(keys[p]));
      }
    }
    if (rest > 0) {
      auto f = std::make_shared<HessianFactor>();
      f->keys.assign(keys.begin() + m, keys.end());
      for (Key k : f->keys) f->dims.push_back(in.dim->at(k));
      // The lower triangle only, as HessianFactor::H promises: half the product.
      f->H = H.bottomRightCorner(rest, rest);
      f->H.triangularView<Eigen::Lower>() -= S_all.transpose() * S_all;
      f->g = g.tail(rest) - S_all.transpose() * d_all;
      // Only the last frontal's conditional carries a marginal (the clique separator's).
      marg[i + m - 1] = f;
      buckets[pos.at(keys[m])].push_back(f);
    }
    i += m;
  }

  // Assemble cliques from the root down (reverse elimination order).
  for (int i = n - 1; i >= 0; --i) {
    Conditional& c = conds[i];
    const Key v = c.key;
    if (c.parents.empty()) {
      auto clique = std::make_shared<Clique>();
      clique->fresh = true;
      clique->conditionals.push_back(std::move(c));
      out->clique_of[v] = clique.get();
      out->roots.push_back(clique);
      ++out->cliques;
      continue;
    }
    Clique* parent = out->clique_of.at(c.parents.front());
    if (c.parents.size() == parent->conditionals.size() + parent->separator.size()) {
      parent->conditionals.insert(parent->conditionals.begin(), std::move(c));
      out->clique_of[v] = parent;
    } else {
      auto clique = std::make_shared<Clique>();
      clique->fresh = true;
      clique->separator = c.parents;
      clique->marginal = marg[i];
      clique->conditionals.push_back(std::move(c));
      clique->parent = parent;
      out->clique_of[v] = clique.get();
      parent->children.push_back(clique);
      ++out->cliques;
    }
  }
  return true;
}

}  // namespace mvio
