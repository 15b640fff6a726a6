#include "motionstyle/elastic_patch_matcher.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <omp.h>

namespace motionstyle {
namespace {

// Banks with fewer patches are scored in one product: splitting them costs more in thread
// start-up than it saves.
constexpr int kParallelBankPatches = 8192;
constexpr int kBankBlock = 2048;

struct BestMatch {
  float similarity = -std::numeric_limits<float>::infinity();
  int patch = 0;
};

// Flattened, unit-length windows: row r is `sequence` sampled at frames[r * L .. r * L + L).
RowMatrixXf Candidates(const RowMatrixXf& sequence, const std::vector<double>& frames, int L) {
  const int rows = static_cast<int>(frames.size()) / L;
  const RowMatrixXf samples = SampleRows(sequence, frames.data(), static_cast<int>(frames.size()));
  RowMatrixXf flat = Eigen::Map<const RowMatrixXf>(samples.data(), rows, static_cast<Eigen::Index>(L) * samples.cols());
  for (int r = 0; r < rows; ++r) {
    const float norm = flat.row(r).norm();
    if (norm > 0) flat.row(r) /= norm;
  }
  return flat;
}

// For each candidate row, the most similar bank patch (cosine: both sides are unit length).
std::vector<BestMatch> BestMatches(const RowMatrixXf& candidates, const StyleBank& bank) {
  const int rows = static_cast<int>(candidates.rows());
  const int patches = bank.num_patches();
  auto score_block = [&](int first, int count, std::vector<BestMatch>* best) {
    const RowMatrixXf scores = candidates * bank.patches.middleRows(first, count).transpose();
    for (int r = 0; r < rows; ++r) {
      Eigen::Index at;
      const float s = scores.row(r).maxCoeff(&at);
      if (s > (*best)[r].similarity) (*best)[r] = {s, first + static_cast<int>(at)};
    }
  };
  std::vector<BestMatch> best(rows);
  if (patches < kParallelBankPatches || omp_get_max_threads() == 1) {
    score_block(0, patches, &best);
    return best;
  }
  const int blocks = (patches + kBankBlock - 1) / kBankBlock;
  std::vector<std::vector<BestMatch>> partial(blocks, std::vector<BestMatch>(rows));
#pragma omp parallel for schedule(dynamic)
  for (int b = 0; b < blocks; ++b)
    score_block(b * kBankBlock, std::min(kBankBlock, patches - b * kBankBlock), &partial[b]);
  for (const auto& p : partial)
    for (int r = 0; r < rows; ++r)
      if (p[r].similarity > best[r].similarity) best[r] = p[r];
  return best;
}

}  // namespace

std::vector<int> CandidateLengths(int patch_frames, double range, int step) {
  std::vector<int> lengths;
  const int reach = step > 0 ? static_cast<int>(std::floor(range * patch_frames / step + 1e-9)) : 0;
  for (int k = -reach; k <= reach; ++k)
    if (patch_frames + k * step >= 1) lengths.push_back(patch_frames + k * step);
  return lengths;
}

RowMatrixXf SampleRows(const RowMatrixXf& sequence, const double* source_frames, int count) {
  const int last = static_cast<int>(sequence.rows()) - 1;
  RowMatrixXf out(count, sequence.cols());
  for (int i = 0; i < count; ++i) {
    const double t = std::clamp(source_frames[i], 0.0, static_cast<double>(last));
    const int f = std::min(static_cast<int>(t), std::max(last - 1, 0));
    const float a = static_cast<float>(t - f);
    out.row(i) = last == 0 ? sequence.row(0) : ((1 - a) * sequence.row(f) + a * sequence.row(f + 1)).eval();
  }
  return out;
}

PatchChoice ChooseElasticPatch(const RowMatrixXf& whitened, int start, const StyleBank& bank,
                               const ElasticSearch& search, double target_end) {
  const int L = bank.patch_frames;
  const int n_lengths = static_cast<int>(search.lengths.size());
  std::vector<double> frames(static_cast<std::size_t>(n_lengths) * L);
  for (int c = 0; c < n_lengths; ++c)
    for (int i = 0; i < L; ++i) frames[c * L + i] = start + static_cast<double>(i) * search.lengths[c] / L;
  const std::vector<BestMatch> best = BestMatches(Candidates(whitened, frames, L), bank);
  int chosen = 0;
  double chosen_score = -std::numeric_limits<double>::infinity();
  for (int c = 0; c < n_lengths; ++c) {
    double score = best[c].similarity;
    if (search.target_length > 0) {
      const double drift = (start + search.lengths[c] - target_end) / L;
      score -= search.tempo_weight * drift * drift;
    }
    if (score > chosen_score) chosen_score = score, chosen = c;
  }
  return {start, search.lengths[chosen], best[chosen].patch, best[chosen].similarity};
}

std::vector<PatchChoice> MatchWindows(const RowMatrixXf& whitened, const std::vector<double>& frames,
                                      const StyleBank& bank) {
  const int L = bank.patch_frames;
  const std::vector<BestMatch> best = BestMatches(Candidates(whitened, frames, L), bank);
  std::vector<PatchChoice> out;
  for (std::size_t i = 0; i < best.size(); ++i)
    out.push_back({static_cast<int>(frames[i * L]), L, best[i].patch, best[i].similarity});
  return out;
}

PatchPlan MatchElasticPatches(const RowMatrixXf& whitened_source, const StyleBank& bank, const ElasticSearch& search) {
  const int L = bank.patch_frames;
  const double last = static_cast<double>(whitened_source.rows() - 1);
  PatchPlan plan;
  std::vector<double> full_map;  // the map before it is cut at the source's end
  for (int start = 0; plan.patches.empty() || start < last;) {
    const double target_end = search.target_length * static_cast<double>(plan.patches.size() + 1);
    const PatchChoice choice = ChooseElasticPatch(whitened_source, start, bank, search, target_end);
    plan.patches.push_back(choice);
    for (int i = 0; i < L; ++i) full_map.push_back(start + static_cast<double>(i) * choice.source_length / L);
    start += choice.source_length;
  }

  // Seams, all at once: windows of the time map from one patch centre to the next.
  const int seams = static_cast<int>(plan.patches.size()) - 1;
  if (seams > 0) {
    const std::vector<double> seam_frames(full_map.begin() + L / 2, full_map.begin() + L / 2 + static_cast<long>(seams) * L);
    plan.seams = MatchWindows(whitened_source, seam_frames, bank);
  }
  for (double f : full_map) {
    if (f > last + 1e-9) break;
    plan.time_map.source_frame.push_back(f);
  }
  return plan;
}

}  // namespace motionstyle
