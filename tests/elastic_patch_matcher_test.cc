// The patch search against a brute-force one written from its definition: every candidate
// window sampled, flattened and compared with every flattened bank patch by cosine similarity.
#include "motionstyle/elastic_patch_matcher.h"

#include "../engine/src/row_product.h"

#include <limits>
#include <random>

#include <gtest/gtest.h>

namespace motionstyle {
namespace {

// A bank of random whitened latents (clip and mirror of `clip_frames` each), patches of L.
StyleBank RandomBank(int clip_frames, int latent, int L, unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<float> normal;
  StyleBank bank;
  bank.clip_frames = clip_frames;
  bank.whitened.resize(2 * clip_frames, latent);
  for (Eigen::Index i = 0; i < bank.whitened.size(); ++i) bank.whitened.data()[i] = normal(random);
  bank.height.assign(2 * clip_frames, 0.f);
  bank.speed.assign(2 * clip_frames, 0.f);
  return WithPatchFrames(bank, L);
}

RowMatrixXf RandomSequence(int frames, int latent, unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<float> normal;
  RowMatrixXf x(frames, latent);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = normal(random);
  return x;
}

struct Brute {
  float similarity = -std::numeric_limits<float>::infinity();
  int patch = 0;
};

// Cosine similarity of the window sampled at frames[0 .. L) with every patch, in double.
Brute BruteForce(const RowMatrixXf& sequence, const double* frames, const StyleBank& bank) {
  const int L = bank.patch_frames;
  const Eigen::MatrixXd window = SampleRows(sequence, frames, L).cast<double>();
  Brute best;
  for (int p = 0; p < bank.num_patches(); ++p) {
    const Eigen::MatrixXd patch = bank.whitened.middleRows(bank.patch_start[p], L).cast<double>();
    const float s = static_cast<float>((window.array() * patch.array()).sum() / (window.norm() * patch.norm()));
    if (s > best.similarity) best = {s, p};
  }
  return best;
}

TEST(StyleBankPatches, EveryWindowInsideEachHalfWithItsLength) {
  const StyleBank bank = RandomBank(40, 8, 6, 1);
  ASSERT_EQ(bank.num_patches(), 2 * (40 - 6 + 1));
  ASSERT_EQ(bank.patch_norm.size(), bank.patch_start.size());
  EXPECT_EQ(bank.patch_start.front(), 0);
  EXPECT_EQ(bank.patch_start[34], 34);
  EXPECT_EQ(bank.patch_start[35], 40);  // the mirror's first patch: none straddles the join
  EXPECT_EQ(bank.patch_start.back(), 80 - 6);
  for (int p : {0, 17, 35, 69})
    EXPECT_NEAR(bank.patch_norm[p], bank.whitened.middleRows(bank.patch_start[p], 6).norm(), 1e-4f);
}

TEST(MatchWindows, EqualsBruteForceAtFractionalFrames) {
  const StyleBank bank = RandomBank(60, 12, 8, 2);
  const RowMatrixXf source = RandomSequence(90, 12, 3);
  std::vector<double> frames;
  for (int w = 0; w < 7; ++w)
    for (int i = 0; i < 8; ++i) frames.push_back(w * 14.5 + i * 1.17);  // fractional; the last window runs past the end
  const std::vector<PatchChoice> got = MatchWindows(source, frames, bank);
  ASSERT_EQ(got.size(), 7u);
  for (int w = 0; w < 7; ++w) {
    const Brute want = BruteForce(source, frames.data() + w * 8, bank);
    EXPECT_EQ(got[w].bank_patch, want.patch) << "window " << w;
    EXPECT_NEAR(got[w].similarity, want.similarity, 1e-5f) << "window " << w;
    EXPECT_EQ(got[w].source_length, 8);
  }
}

TEST(ChooseElasticPatch, PicksTheBestLengthAndPatchWithTheTempoPrior) {
  const StyleBank bank = RandomBank(50, 10, 8, 4);
  const RowMatrixXf source = RandomSequence(70, 10, 5);
  ElasticSearch search;
  search.lengths = CandidateLengths(8, 0.25, 2);
  ASSERT_EQ(search.lengths, (std::vector<int>{6, 8, 10}));
  for (double weight : {0.0, 0.5, 50.0}) {
    search.target_length = weight > 0 ? 9 : 0;
    search.tempo_weight = weight;
    const int start = 13;
    const double target_end = start + 9.5;
    double best_score = -std::numeric_limits<double>::infinity();
    int best_length = 0, best_patch = 0;
    for (int length : search.lengths) {
      std::vector<double> frames;
      for (int i = 0; i < 8; ++i) frames.push_back(start + static_cast<double>(i) * length / 8);
      const Brute b = BruteForce(source, frames.data(), bank);
      const double drift = (start + length - target_end) / 8;
      const double score = b.similarity - (weight > 0 ? weight * drift * drift : 0);
      if (score > best_score) best_score = score, best_length = length, best_patch = b.patch;
    }
    const PatchChoice got = ChooseElasticPatch(source, start, bank, search, target_end);
    EXPECT_EQ(got.source_start, start);
    EXPECT_EQ(got.source_length, best_length) << "tempo weight " << weight;
    EXPECT_EQ(got.bank_patch, best_patch) << "tempo weight " << weight;
  }
}

// The search streams the bank's prepared transpose (StyleBank::search_weights); a bank put
// together without it (or whose latents changed shape since) is laid out by the search
// itself, with the same results.
TEST(MatchWindows, WithOrWithoutTheBanksPreparedProductTheSameChoices) {
  const StyleBank bank = RandomBank(60, 12, 8, 9);
  ASSERT_NE(bank.search_weights, nullptr);
  EXPECT_EQ(bank.search_weights->rows(), 12);
  EXPECT_EQ(bank.search_weights->cols(), 120);
  EXPECT_EQ(WithPatchFrames(bank, 6).search_weights, bank.search_weights);  // shared, not laid out again
  StyleBank bare = bank;
  bare.search_weights.reset();
  StyleBank stale = bank;
  stale.whitened = (-bank.whitened.topRows(100)).eval();  // other latents, 50 + 50 frames: the product no longer fits
  stale.clip_frames = 50;
  StyleBank stale_rebuilt = WithPatchFrames(stale, 8);
  stale.patch_start = stale_rebuilt.patch_start, stale.patch_norm = stale_rebuilt.patch_norm;
  EXPECT_TRUE(bank.has_search_weights());
  EXPECT_FALSE(bare.has_search_weights());
  EXPECT_FALSE(stale.has_search_weights());
  const RowMatrixXf source = RandomSequence(90, 12, 10);
  std::vector<double> frames;
  for (int w = 0; w < 9; ++w)
    for (int i = 0; i < 8; ++i) frames.push_back(w * 9.25 + i * 1.05);
  const std::vector<PatchChoice> prepared = MatchWindows(source, frames, bank), laid_out = MatchWindows(source, frames, bare);
  ASSERT_EQ(prepared.size(), laid_out.size());
  for (std::size_t w = 0; w < prepared.size(); ++w) {
    EXPECT_EQ(prepared[w].bank_patch, laid_out[w].bank_patch) << "window " << w;
    EXPECT_EQ(prepared[w].similarity, laid_out[w].similarity) << "window " << w;
  }
  const std::vector<PatchChoice> shrunk = MatchWindows(source, frames, stale);
  for (std::size_t w = 0; w < shrunk.size(); ++w) {
    const Brute want = BruteForce(source, frames.data() + w * 8, stale);
    EXPECT_EQ(shrunk[w].bank_patch, want.patch) << "window " << w;
    EXPECT_NEAR(shrunk[w].similarity, want.similarity, 1e-5f) << "window " << w;
  }
}

// A one-frame source: every sample is that frame (no neighbour to interpolate with).
TEST(MatchWindows, OneFrameSource) {
  const StyleBank bank = RandomBank(20, 4, 5, 8);
  const RowMatrixXf source = RandomSequence(1, 4, 9);
  const std::vector<double> frames(5, 0.0);
  const std::vector<PatchChoice> got = MatchWindows(source, frames, bank);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].bank_patch, BruteForce(source, frames.data(), bank).patch);
}

}  // namespace
}  // namespace motionstyle
