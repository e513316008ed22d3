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
#include <benchmark/benchmark.h>

#include "../test/test_synthetic.hpp"
#include "opencv2/calib3d.hpp"

#include <map>

namespace {

using namespace opencv_test::recog3d_test;

const PlaneScene& scenario(int matches, int inlierPct)
{
    static std::map<std::pair<int, int>, PlaneScene> cache;
    const std::pair<int, int> key(matches, inlierPct);
    std::map<std::pair<int, int>, PlaneScene>::iterator it = cache.find(key);
    if (it == cache.end())
    {
        const Size size(640, 480);
        Matx33d R;
        Vec3d t;
        orbitCamera(50., 3., R, t, 10.);
        const Matx33d H = planeHomography(intrinsics(600, size), intrinsics(600, size), R, t, Vec3d(0, 0, 1), 3.);
        const int nIn = matches * inlierPct / 100;
        it = cache.insert(std::make_pair(key, makePlaneScene(H, nIn, matches - nIn, 1000 + matches + inlierPct))).first;
    }
    return it->second;
}

const int kRecog3D = -1, kRecog3D3D = -2;

/** Our pipeline on one view: vote, then verify clusters in vote order until one is not
rejected. With `twoPlane`, an undecided cluster also gets the second-plane search among
the following clusters (homography3d), whose time is included. */
bool runRecog3D(const PlaneScene& s, const Ptr<SimilarityHough>& hough, const Ptr<HomographyHoughVerifier>& ver,
                const Ptr<TwoPlaneEpipolarConsistency>& twoPlane, Matx33d& H, std::vector<char>& mask)
{
    std::vector<HoughCluster> clusters;
    hough->cluster(s.query, s.matches, { s.train }, { s.trainSize }, clusters);
    for (size_t c = 0; c < clusters.size() && c < 10; c++)
    {
        const Verification v =
            ver->verify(s.query, s.train, s.matches, clusters[c].matches, Matx33d::zeros(), s.trainSize, s.querySize);
        if (v.decision == VERIFY_REJECT)
            continue;
        if (twoPlane && v.decision == VERIFY_UNDECIDED)
        {
            std::vector<std::vector<int> > candidates;
            for (size_t c2 = c + 1; c2 < clusters.size() && candidates.size() < 40; c2++)
                candidates.push_back(clusters[c2].matches);
            const TwoPlaneResult r =
                twoPlane->verify(s.query, s.train, s.matches, v, candidates, ver, s.trainSize, s.querySize);
            benchmark::DoNotOptimize(r);
        }
        H = v.transform;
        mask.assign(s.matches.size(), 0);
        for (int i : v.inliers)
            mask[i] = 1;
        return true;
    }
    return false;
}

void Verify(benchmark::State& state, int method)
{
    const PlaneScene& s = scenario((int)state.range(0), (int)state.range(1));
    std::vector<Point2f> p1, p2;
    for (const DMatch& m : s.matches)
    {
        p1.push_back(s.train[m.trainIdx].pt);
        p2.push_back(s.query[m.queryIdx].pt);
    }
    Ptr<SimilarityHough> hough = SimilarityHough::create();
    Ptr<HomographyHoughVerifier> ver = HomographyHoughVerifier::create();
    Ptr<TwoPlaneEpipolarConsistency> twoPlane =
        method == kRecog3D3D ? TwoPlaneEpipolarConsistency::create() : Ptr<TwoPlaneEpipolarConsistency>();
    Matx33d H;
    std::vector<char> mask;
    bool found = false;
    for (auto _ : state)
    {
        if (method == kRecog3D || method == kRecog3D3D)
            found = runRecog3D(s, hough, ver, twoPlane, H, mask);
        else
        {
            Mat m;
            cv::setRNGSeed(1);
            Mat Hm = findHomography(p1, p2, method, 3., m);
            found = !Hm.empty();
            if (found)
            {
                H = Matx33d(Hm);
                mask.assign(m.ptr<uchar>(), m.ptr<uchar>() + m.total());
            }
        }
        benchmark::DoNotOptimize(H);
    }
    int tp = 0, fp = 0, truth = 0;
    for (size_t i = 0; i < s.matches.size(); i++)
    {
        truth += s.isInlier[i];
        if (found && mask[i])
            (s.isInlier[i] ? tp : fp)++;
    }
    state.counters["found"] = found;
    state.counters["precision"] = tp + fp ? (double)tp / (tp + fp) : 0.;
    state.counters["recall"] = truth ? (double)tp / truth : 0.;
    state.counters["transfer_error_px"] = found && truth ? meanTransferError(H, s.H, s.trainSize) : -1.;
}

void registerAll()
{
    const std::pair<const char*, int> methods[] = { { "recog3d_homography", kRecog3D },
                                                    { "recog3d_homography3d", kRecog3D3D }, { "RANSAC", RANSAC },
                                                    { "LMEDS", LMEDS },  { "RHO", RHO },
                                                    { "USAC_DEFAULT", USAC_DEFAULT }, { "USAC_MAGSAC", USAC_MAGSAC },
                                                    { "USAC_ACCURATE", USAC_ACCURATE } };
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
