#include "motionstyle/elastic_patch_matcher.h"

#include "motionstyle/clip.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <omp.h>

#include "row_product.h"

namespace motionstyle {
namespace {

// Blocks of source-by-bank products hold at most this many floats (8 MiB) beyond the rows one
// window needs; a bank this wide is also scored in parallel chunks of positions.
constexpr Eigen::Index kProductBlockFloats = Eigen::Index{1} << 21;
constexpr int kParallelPositions = 8192;

struct BestMatch {
  float similarity = -std::numeric_limits<float>::infinity();
  int patch = 0;
};

}  // namespace

// Dot products of source rows with every bank frame, G = source x bank.whitened^T, computed
// in row blocks as the search reaches them. A window sampled at fractional source frames
// has, with any bank patch, the dot product sum_i (1 - a_i) G[f_i, p + i] + a_i G[f_i + 1, p + i]
// (linear interpolation is linear): 2 L multiply-adds per pair instead of L x latent, one
// small product shared by every candidate length, and no flattened copy of the bank's
// patches. The product streams the bank's own prepared transpose (StyleBank::search_weights),
// so a search of a few rows, as a stream makes, does not repack the bank first.
class SourceBankProducts {
 public:
  SourceBankProducts(const RowMatrixXf& source, const StyleBank& bank) : source_(source) {
    if (bank.has_search_weights()) {
      weights_ = bank.search_weights.get();
    } else {
      own_weights_ = row_product::PreparedWeights(bank.whitened.transpose());
      weights_ = &own_weights_;
    }
  }

  // Makes rows lo..hi (inclusive) of G available, with rows after them when they fit.
  void Cover(int lo, int hi) {
    if (rows_ > 0 && lo >= first_ && hi < first_ + rows_) return;
    const Eigen::Index columns = std::max<Eigen::Index>(1, weights_->padded_cols());
    const int budget = static_cast<int>(std::max<Eigen::Index>(1, kProductBlockFloats / columns));
    first_ = lo;
    rows_ = std::min(static_cast<int>(source_.rows()) - lo, std::max(hi - lo + 1, budget));
    g_.resize(rows_, weights_->padded_cols());
    row_product::RowProduct(source_.row(first_).data(), source_.cols(), rows_, *weights_, g_.data(), g_.cols());
  }
  const float* Row(int r) const { return g_.row(r - first_).data(); }

 private:
  const RowMatrixXf& source_;
  const row_product::PreparedWeights* weights_ = nullptr;
  row_product::PreparedWeights own_weights_;
  RowMatrixXf g_;
  int first_ = 0, rows_ = 0;
};

namespace {

// For each window of L rows of `sequence` sampled at frames[r * L .. r * L + L), the most
// similar bank patch by cosine similarity. Sampling follows SampleRows.
std::vector<BestMatch> BestMatches(const RowMatrixXf& sequence, const double* frames, int windows,
                                   const StyleBank& bank, SourceBankProducts& products) {
  const int L = bank.patch_frames;
  const int last = static_cast<int>(sequence.rows()) - 1;
  // Every start of L consecutive bank frames; those straddling the clip/mirror join are
  // computed but belong to no patch.
  const int positions = static_cast<int>(bank.whitened.rows()) - L + 1;
  std::vector<BestMatch> best(windows);
  if (positions <= 0) return best;
  Eigen::ArrayXf dots(positions);
  std::vector<int> row(L);
  std::vector<float> weight(L);
  for (int r = 0; r < windows; ++r) {
    int lo = last, hi = 0;
    for (int i = 0; i < L; ++i) {
      const double t = std::clamp(frames[r * L + i], 0.0, static_cast<double>(last));
      row[i] = std::min(static_cast<int>(t), std::max(last - 1, 0));
      weight[i] = static_cast<float>(t - row[i]);
      lo = std::min(lo, row[i]);
      hi = std::max(hi, weight[i] != 0 ? row[i] + 1 : row[i]);
    }
    products.Cover(lo, hi);
    auto accumulate = [&](int first, int count) {
      auto d = dots.segment(first, count);
      d.setZero();
      for (int i = 0; i < L; ++i) {
        d += (1 - weight[i]) * Eigen::Map<const Eigen::ArrayXf>(products.Row(row[i]) + i + first, count);
        if (weight[i] != 0) d += weight[i] * Eigen::Map<const Eigen::ArrayXf>(products.Row(row[i] + 1) + i + first, count);
      }
    };
    if (positions < kParallelPositions || omp_get_max_threads() == 1) {
      accumulate(0, positions);
    } else {
      const int chunks = (positions + kParallelPositions / 2 - 1) / (kParallelPositions / 2);
#pragma omp parallel for schedule(static)
      for (int c = 0; c < chunks; ++c) {
        const int first = static_cast<int>(static_cast<long>(positions) * c / chunks);
        accumulate(first, static_cast<int>(static_cast<long>(positions) * (c + 1) / chunks) - first);
      }
    }
    const float norm = SampleRows(sequence, frames + r * L, L).norm();
    for (int p = 0; p < bank.num_patches(); ++p) {
      const float scale = norm * bank.patch_norm[p];
      const float s = scale > 0 ? dots[bank.patch_start[p]] / scale : 0.0f;
      if (s > best[r].similarity) best[r] = {s, p};
    }
  }
  return best;
}

PatchChoice ChooseElasticPatchWith(SourceBankProducts& products, const RowMatrixXf& whitened, int start,
                                   const StyleBank& bank, const ElasticSearch& search, double target_end) {
  const int L = bank.patch_frames;
  const int n_lengths = static_cast<int>(search.lengths.size());
  std::vector<double> frames(static_cast<std::size_t>(n_lengths) * L);
  for (int c = 0; c < n_lengths; ++c)
    for (int i = 0; i < L; ++i) frames[c * L + i] = start + static_cast<double>(i) * search.lengths[c] / L;
  const std::vector<BestMatch> best = BestMatches(whitened, frames.data(), n_lengths, bank, products);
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

std::vector<PatchChoice> MatchWindowsWith(SourceBankProducts& products, const RowMatrixXf& whitened,
                                          const std::vector<double>& frames, const StyleBank& bank) {
  const int L = bank.patch_frames;
  const int windows = static_cast<int>(frames.size()) / L;
  const std::vector<BestMatch> best = BestMatches(whitened, frames.data(), windows, bank, products);
  std::vector<PatchChoice> out;
  for (int i = 0; i < windows; ++i) out.push_back({static_cast<int>(frames[i * L]), L, best[i].patch, best[i].similarity});
  return out;
}

}  // namespace

std::vector<int> CandidateLengths(int patch_frames, double range, int step) {
  std::vector<int> lengths;
  const int reach = step > 0 ? static_cast<int>(std::floor(range * patch_frames / step + 1e-9)) : 0;
  for (int k = -reach; k <= reach; ++k)
    if (patch_frames + k * step >= 1) lengths.push_back(patch_frames + k * step);
  return lengths;
}

std::vector<int> ConverterLengths(int patch_frames, bool elastic, double stretch_range, double stretch_step_seconds,
                                  double frame_rate) {
  if (!elastic) return {patch_frames};
  return CandidateLengths(patch_frames, stretch_range, FramesIn(stretch_step_seconds, frame_rate));
}

double TempoTargetLength(int patch_frames, const std::vector<int>& lengths, double style_cadence, double source_cadence) {
  if (!(style_cadence > 0 && source_cadence > 0) || lengths.empty()) return 0;
  return std::clamp(patch_frames * style_cadence / source_cadence, static_cast<double>(lengths.front()),
                    static_cast<double>(lengths.back()));
}

double SeamWeight(int offset, int patch_frames) {
  return 1 - std::abs((offset + 0.5) - patch_frames / 2.0) / (patch_frames / 2.0);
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

PatchSearch::PatchSearch(const RowMatrixXf& whitened, const StyleBank& bank)
    : whitened_(whitened), bank_(bank), products_(std::make_unique<SourceBankProducts>(whitened, bank)) {}
PatchSearch::~PatchSearch() = default;

PatchChoice PatchSearch::Choose(int start, const ElasticSearch& search, double target_end) {
  return ChooseElasticPatchWith(*products_, whitened_, start, bank_, search, target_end);
}

std::vector<PatchChoice> PatchSearch::MatchWindows(const std::vector<double>& frames) {
  return MatchWindowsWith(*products_, whitened_, frames, bank_);
}

PatchChoice ChooseElasticPatch(const RowMatrixXf& whitened, int start, const StyleBank& bank,
                               const ElasticSearch& search, double target_end) {
  return PatchSearch(whitened, bank).Choose(start, search, target_end);
}

std::vector<PatchChoice> MatchWindows(const RowMatrixXf& whitened, const std::vector<double>& frames,
                                      const StyleBank& bank) {
  return PatchSearch(whitened, bank).MatchWindows(frames);
}

}  // namespace motionstyle
