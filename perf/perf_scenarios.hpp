// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// The Verify scenarios, shared by the Google Benchmark suite (perf/perf_verify.cpp) and
// the OpenCV-style perf tests of the OpenCV build (perf/opencv/perf_verify.cpp): one
// plane under 50 degrees of out-of-plane rotation, matches with 1 px noise and the given
// share of inliers (0 = no object), generated once per scenario with a fixed seed.
#ifndef OPENCV_RECOG3D_PERF_SCENARIOS_HPP
#define OPENCV_RECOG3D_PERF_SCENARIOS_HPP

#include "../test/test_synthetic.hpp"

#include <map>

namespace opencv_test {
namespace recog3d_test {

inline const PlaneScene& scenario(int matches, int inlierPct)
{
    static std::map<std::pair<int, int>, PlaneScene> cache;
    const std::pair<int, int> key(matches, inlierPct);
    std::map<std::pair<int, int>, PlaneScene>::iterator it = cache.find(key);
    if (it == cache.end())
    {
        const Matx33d H = orbitPlaneHomography(50.);
        const int nIn = matches * inlierPct / 100;
        it = cache.insert(std::make_pair(key, makePlaneScene(H, nIn, matches - nIn, 1000 + matches + inlierPct))).first;
    }
    return it->second;
}


/** Our pipeline on one view: vote, then verify clusters in vote order until one is not
rejected. With `twoPlane`, an undecided cluster also gets the second-plane search among
the following clusters (homography3d), whose time is included; when the pair is
consistent, `mask` holds the inliers of both planes. */
inline bool runRecog3D(const PlaneScene& s, const Ptr<SimilarityHough>& hough, const Ptr<HomographyHoughVerifier>& ver,
                       const Ptr<TwoPlaneEpipolarConsistency>& twoPlane, Matx33d& H, std::vector<char>& mask,
                       TwoPlaneResult& second)
{
    std::vector<HoughCluster> clusters;
    hough->cluster(s.query, s.matches, { s.train }, { s.trainSize }, clusters);
    for (size_t c = 0; c < clusters.size() && c < 10; c++)
    {
        const Verification v =
            ver->verify(s.query, s.train, s.matches, clusters[c].matches, Matx33d::zeros(), s.trainSize, s.querySize);
        if (v.decision == VERIFY_REJECT)
            continue;
        second = TwoPlaneResult();
        if (twoPlane && v.decision == VERIFY_UNDECIDED)
        {
            std::vector<std::vector<int> > candidates;
            for (size_t c2 = c + 1; c2 < clusters.size() && candidates.size() < 40; c2++)
                candidates.push_back(clusters[c2].matches);
            second = twoPlane->verify(s.query, s.train, s.matches, v, candidates, ver, s.trainSize, s.querySize);
        }
        H = v.transform;
        mask.assign(s.matches.size(), 0);
        for (int i : v.inliers)
            mask[i] = 1;
        if (second.decision == TWO_PLANE_CONSISTENT)  // the second plane's inliers count too
            for (int i : second.inliers2)
                mask[i] = 1;
        return true;
    }
    return false;
}

//! The box-corner scene of makeBoxCornerScene(), generated once per scenario.
inline const TwoPlaneScene& twoPlaneScenario(int matches, int inlierPct)
{
    static std::map<std::pair<int, int>, TwoPlaneScene> cache;
    const std::pair<int, int> key(matches, inlierPct);
    std::map<std::pair<int, int>, TwoPlaneScene>::iterator it = cache.find(key);
    if (it == cache.end())
        it = cache.insert(std::make_pair(key, makeBoxCornerScene(matches, inlierPct, 3000 + matches + inlierPct))).first;
    return it->second;
}

/** Inlier precision and recall of `mask` against the scenario's truth (0 when nothing was found). */
inline void scoreMask(const PlaneScene& s, bool found, const std::vector<char>& mask, double& precision, double& recall)
{
    int tp = 0, fp = 0, truth = 0;
    for (size_t i = 0; i < s.matches.size(); i++)
    {
        truth += s.isInlier[i];
        if (found && mask[i])
            (s.isInlier[i] ? tp : fp)++;
    }
    precision = tp + fp ? (double)tp / (tp + fp) : 0.;
    recall = truth ? (double)tp / truth : 0.;
}

} // namespace recog3d_test
} // namespace opencv_test

#endif
