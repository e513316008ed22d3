// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Verify/<method>/<matches>/<inlier_pct>: one plane under 50 degrees of
// out-of-plane rotation, matches with 1 px noise and the given share of inliers
// (0 = no object), generated once per scenario with a fixed seed and shuffled.
// Every method gets the same matches; recog3d's time includes Hough voting, and for
// recog3d_homography3d the second-plane search of an undecided cluster (a one-plane scene
// has no second plane, so this is its cost when it finds nothing).
// Counters: inlier precision and recall against the truth, and the mean transfer
// error of the returned model over the training view.
// VerifyTwoPlane/<method>/<matches>/<inlier_pct>: the same on two planes of a box corner
// (perf_scenarios.hpp), with homography3d as the strict classifier.
#include <benchmark/benchmark.h>

#include "perf_scenarios.hpp"
#include "opencv2/calib3d.hpp"

#include <algorithm>

namespace {

using namespace opencv_test::recog3d_test;

const int kRecog3D = -1, kRecog3D3D = -2;

//! The matched points of a scene, for findHomography.
void matchedPoints(const PlaneScene& s, std::vector<Point2f>& p1, std::vector<Point2f>& p2)
{
    for (const DMatch& m : s.matches)
    {
        p1.push_back(s.train[m.trainIdx].pt);
        p2.push_back(s.query[m.queryIdx].pt);
    }
}

//! One call of `method`: ours (voting + verification, see runRecog3D()) or findHomography.
bool runMethod(int method, const PlaneScene& s, const std::vector<Point2f>& p1, const std::vector<Point2f>& p2,
               const Ptr<SimilarityHough>& hough, const Ptr<HomographyHoughVerifier>& ver,
               const Ptr<TwoPlaneEpipolarConsistency>& twoPlane, Matx33d& H, std::vector<char>& mask,
               TwoPlaneResult& second)
{
    if (method == kRecog3D || method == kRecog3D3D)
        return runRecog3D(s, hough, ver, twoPlane, H, mask, second);
    Mat m;
    cv::setRNGSeed(1);
    const Mat Hm = findHomography(p1, p2, method, 3., m);
    if (Hm.empty())
        return false;
    H = Matx33d(Hm);
    mask.assign(m.ptr<uchar>(), m.ptr<uchar>() + m.total());
    return true;
}

/** Times `method` on `s` (the benchmark loop). With `strict`, our homography3d accepts on the
3D check only (acceptFraction 1). Returns whether a model was found, with its mask and,
for homography3d, the second plane. */
bool timeMethod(benchmark::State& state, int method, const PlaneScene& s, bool strict, Matx33d& H,
                std::vector<char>& mask, TwoPlaneResult& second)
{
    std::vector<Point2f> p1, p2;
    matchedPoints(s, p1, p2);
    Ptr<SimilarityHough> hough = SimilarityHough::create();
    Ptr<HomographyHoughVerifier> ver = HomographyHoughVerifier::create();
    Ptr<TwoPlaneEpipolarConsistency> twoPlane;
    if (method == kRecog3D3D)
    {
        twoPlane = TwoPlaneEpipolarConsistency::create();
        if (strict)
            ver->setAcceptFraction(1.);
    }
    bool found = false;
    for (auto _ : state)
    {
        found = runMethod(method, s, p1, p2, hough, ver, twoPlane, H, mask, second);
        benchmark::DoNotOptimize(mask);
    }
    return found;
}

//! Counters found, precision and recall (against the scene's truth).
void setQualityCounters(benchmark::State& state, const PlaneScene& s, bool found, const std::vector<char>& mask)
{
    double precision, recall;
    scoreMask(s, found, mask, precision, recall);
    state.counters["found"] = found;
    state.counters["precision"] = precision;
    state.counters["recall"] = recall;
}

/** Times `method` on the scene and sets the quality counters; returns whether a model
was found (`H`, and for the two-plane scene `second`). */
bool measure(benchmark::State& state, int method, const PlaneScene& s, bool twoPlane, Matx33d& H,
             TwoPlaneResult& second)
{
    std::vector<char> mask;
    const bool found = timeMethod(state, method, s, twoPlane, H, mask, second);
    setQualityCounters(state, s, found, mask);
    return found;
}

void Verify(benchmark::State& state, int method)
{
    const PlaneScene& s = scenario((int)state.range(0), (int)state.range(1));
    Matx33d H;
    TwoPlaneResult second;
    const bool found = measure(state, method, s, false, H, second);
    state.counters["transfer_error_px"] = found && std::count(s.isInlier.begin(), s.isInlier.end(), 1) > 0 ? meanTransferError(H, s.H, s.trainSize) : -1.;
}

/** VerifyTwoPlane/<method>/<matches>/<inlier_pct>: the two-plane scene. Our homography3d
runs as the strict classifier (acceptFraction 1: every valid H1 goes to the 3D check);
precision and recall are over the inliers of both planes, so a single homography
recalls about half. Counter `consistent`: the pair passed Eq. 7. */
void VerifyTwoPlane(benchmark::State& state, int method)
{
    const TwoPlaneScene& s = twoPlaneScenario((int)state.range(0), (int)state.range(1));
    Matx33d H;
    TwoPlaneResult second;
    const bool found = measure(state, method, s, true, H, second);
    state.counters["consistent"] = found && second.decision == TWO_PLANE_CONSISTENT;
}

void registerAll()
{
    const std::pair<const char*, int> methods[] = { { "recog3d_homography", kRecog3D },
                                                    { "recog3d_homography3d", kRecog3D3D }, { "RANSAC", RANSAC },
                                                    { "LMEDS", LMEDS },  { "RHO", RHO },
                                                    { "USAC_DEFAULT", USAC_DEFAULT }, { "USAC_MAGSAC", USAC_MAGSAC },
                                                    { "USAC_ACCURATE", USAC_ACCURATE } };
    for (const auto& m : methods)
        for (int n : { 100, 1000 })
            for (int pct : { 90, 50, 20 })
            {
                const std::string name = std::string("VerifyTwoPlane/") + m.first;
                const int method = m.second;
                benchmark::RegisterBenchmark(name.c_str(), [method](benchmark::State& st) { VerifyTwoPlane(st, method); })
                    ->Args({ n, pct })
                    ->Unit(benchmark::kMicrosecond);
            }
    for (const auto& m : methods)
        for (int n : { 100, 1000, 5000 })
            for (int pct : { 90, 50, 20, 5, 0 })
            {
                // Args append "/<matches>/<inlier_pct>" to the name.
                const std::string name = std::string("Verify/") + m.first;
                const int method = m.second;
                benchmark::RegisterBenchmark(name.c_str(), [method](benchmark::State& st) { Verify(st, method); })
                    ->Args({ n, pct })
                    ->Unit(benchmark::kMicrosecond);
            }
}

} // namespace

int main(int argc, char** argv)
{
    registerAll();  // Verify/...; perf_recognize.cpp registers Recognize/... at start-up
    benchmark::Initialize(&argc, argv);
    benchmark::RunSpecifiedBenchmarks();
    return 0;
}
