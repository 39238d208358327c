#include "control/mesh_score.h"

#include "calibration/calibration_file.h"
#include "metric/msdm.h"
#include "metric/msdm2.h"

#include <string>

namespace msdm {

const char* score_metric_name(ScoreMetric metric) { return metric == ScoreMetric::msdm ? "msdm" : "msdm2"; }

ScoreBudget budget_from_mos(double max_mos, const std::string& calibration_path) {
  ScoreBudget b;
  double floor_score = 0.0;
  if (calibration_path.empty()) {
    b.metric = ScoreMetric::msdm;
    floor_score = psychometric(0.0);
    if (!(max_mos > floor_score && max_mos < 1.0))
      throw Error("opinion-score budget " + message_number(max_mos) + " outside (" + message_number(floor_score) +
                  ", 1): the seed's MSDM curve (eq. 17) predicts " + message_number(floor_score) +
                  " for an unchanged mesh");
    b.value = psychometric_inverse(max_mos);  // seed eq. 17 inverted
    return b;
  }
  const Calibration c = read_calibration(calibration_path);
  if (c.metric == "msdm")
    b.metric = ScoreMetric::msdm;
  else if (c.metric == "msdm2")
    b.metric = ScoreMetric::msdm2;
  else
    throw Error(calibration_path + ": calibrated for metric '" + c.metric + "'; only msdm and msdm2 budgets are supported");
  // A budget is a largest visible distortion: the seed's scores grow with
  // the metric (eq. 17 with b < 0). A curve that falls (b > 0) was fitted to
  // quality scores, on which "at most Y" would ask for the worst meshes.
  if (c.b > 0)
    throw Error(calibration_path + ": its curve falls as " + c.metric + " grows (b = " + message_number(c.b) +
                "): the scores are of quality, while --max-mos bounds a score of visible distortion that grows "
                "with the metric (seed eq. 17); calibrate on the scores reversed (scale - mos)");
  floor_score = c.predict(0.0);
  if (!(max_mos > floor_score))
    throw Error("opinion-score budget " + message_number(max_mos) + " is at or below " + message_number(floor_score) +
                ", the score " + calibration_path + " predicts for an unchanged mesh");
  if (!(max_mos < c.scale))
    throw Error("opinion-score budget " + message_number(max_mos) + " is at or above the top of " + calibration_path +
                "'s scale (" + message_number(c.scale) + "): every mesh meets it, so it bounds nothing");
  b.value = c.inverse(max_mos);
  if (!(b.value > 0.0))
    throw Error(calibration_path + ": the budget " + message_number(max_mos) + " maps to no positive metric value");
  return b;
}

MeshScorer::MeshScorer(const Mesh& reference, ScoreMetric metric, int threads)
    : reference_(Surface::from_mesh(reference)), metric_(metric), threads_(threads) {}

double MeshScorer::score(const Mesh& candidate) const {
  const Surface test = Surface::from_mesh(candidate);
  if (metric_ == ScoreMetric::msdm) {
    MsdmOptions opt;
    opt.threads = threads_;
    return msdm(reference_, test, opt).value;
  }
  Msdm2Options opt;
  opt.threads = threads_;
  return msdm2(reference_, test, false, opt).value;
}

double MeshScorer::score_any(const Mesh& candidate) const {
  if (metric_ == ScoreMetric::msdm2) return score(candidate);
  const Surface test = Surface::from_mesh(candidate);
  MsdmOptions opt;
  opt.threads = threads_;
  opt.project = true;
  return msdm(reference_, test, opt).value;
}

const char* MeshScorer::any_name() const { return metric_ == ScoreMetric::msdm ? "msdm_projected" : "msdm2"; }

}  // namespace msdm
