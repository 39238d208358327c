// OpenMesh Decimater modules driven by the incremental MSDM2 engine (issue 3,
// "OpenMesh Decimater modules"), usable with any OpenMesh Decimater on
// msdm::Mesh and combinable with OpenMesh's own modules:
//
//   msdm::Msdm2Engine engine(reference, mesh);
//   OpenMesh::Decimater::DecimaterT<msdm::Mesh> decimater(mesh);
//   OpenMesh::Decimater::ModQuadricT<msdm::Mesh>::Handle quadric;        // ranks
//   msdm::ModMsdm2BudgetT<msdm::Mesh>::Handle budget;                    // vetoes
//   decimater.add(quadric);
//   decimater.add(budget);
//   decimater.module(budget).set_engine(&engine, 0.3);
//   decimater.initialize();
//   decimater.decimate_to(target);
//
// or ModMsdm2CostT as the priority module (collapses ranked by the change of
// the pooled MSDM2 sum they make). Both keep the engine in step with the
// collapses the Decimater makes (the engine ignores the second of two
// modules reporting the same collapse).
//
// OpenMesh's Decimater evaluates a candidate when it is queued and re-queues
// only the one-ring of a collapse, so a veto or a cost can be stale by the
// time the candidate is taken. The engine's value() is always exact; the
// control loop msdm::simplify() re-checks every collapse before making it and
// is the one that guarantees a budget.
#pragma once

#include "metric/engine.h"
#include "metric/mesh.h"

#include <OpenMesh/Tools/Decimater/ModBaseT.hh>

#include <algorithm>
#include <type_traits>

namespace msdm {

/// Shared part: forwards the Decimater's collapses to the engine.
template <class MeshT>
class ModMsdm2BaseT : public OpenMesh::Decimater::ModBaseT<MeshT> {
  static_assert(std::is_same<MeshT, Mesh>::value, "the MSDM2 modules work on msdm::Mesh");

 public:
  using Base = OpenMesh::Decimater::ModBaseT<MeshT>;
  using CollapseInfo = typename Base::CollapseInfo;
  ModMsdm2BaseT(MeshT& mesh, bool binary) : Base(mesh, binary) {}

  /// The engine must be built on the Decimater's mesh; the budget (largest
  /// MSDM2 allowed, <= 0 for none) is checked in both modules.
  void set_engine(Msdm2Engine* engine, double max_msdm2 = 0.0) {
    engine_ = engine;
    budget_ = max_msdm2;
  }
  void preprocess_collapse(const CollapseInfo& ci) override {
    if (engine_) engine_->before_collapse(ci.v0v1);
  }
  void postprocess_collapse(const CollapseInfo&) override {
    if (engine_) engine_->after_collapse();
  }
  std::size_t vetoed() const { return vetoed_; }

 protected:
  Msdm2Engine* engine_ = nullptr;
  double budget_ = 0.0;
  std::size_t vetoed_ = 0;
};

/// Binary module: ILLEGAL_COLLAPSE when the collapse would take MSDM2 over
/// the budget (exact what-if on the state when the candidate is evaluated).
template <class MeshT>
class ModMsdm2BudgetT : public ModMsdm2BaseT<MeshT> {
 public:
  DECIMATING_MODULE(ModMsdm2BudgetT, MeshT, Msdm2Budget);
  explicit ModMsdm2BudgetT(MeshT& mesh) : ModMsdm2BaseT<MeshT>(mesh, true) {}
  float collapse_priority(const CollapseInfo& ci) override {
    if (!this->engine_ || this->budget_ <= 0.0) return Base::LEGAL_COLLAPSE;
    if (this->engine_->score_after_collapse(ci.v0v1).value > this->budget_) {
      ++this->vetoed_;
      return Base::ILLEGAL_COLLAPSE;
    }
    return Base::LEGAL_COLLAPSE;
  }
};

/// Float module: priority = the increase of the pooled sum of local^3 the
/// collapse makes (of the value, for a symmetric engine; 0 when it
/// decreases); ILLEGAL_COLLAPSE over the budget.
template <class MeshT>
class ModMsdm2CostT : public ModMsdm2BaseT<MeshT> {
 public:
  DECIMATING_MODULE(ModMsdm2CostT, MeshT, Msdm2Cost);
  explicit ModMsdm2CostT(MeshT& mesh) : ModMsdm2BaseT<MeshT>(mesh, false) {}
  float collapse_priority(const CollapseInfo& ci) override {
    if (!this->engine_) return Base::LEGAL_COLLAPSE;
    const Msdm2Score now = this->engine_->score();
    const Msdm2Score after = this->engine_->score_after_collapse(ci.v0v1);
    if (this->budget_ > 0.0 && after.value > this->budget_) {
      ++this->vetoed_;
      return Base::ILLEGAL_COLLAPSE;
    }
    // One direction: the change of its pooled sum; symmetric: of the value
    // (two sums over different vertex sets).
    const double cost = this->engine_->sides() == Msdm2Sides::symmetric ? after.value - now.value
                                                                         : after.pooled_sum - now.pooled_sum;
    return float(std::max(0.0, cost));
  }
};

}  // namespace msdm
