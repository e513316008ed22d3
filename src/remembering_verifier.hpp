// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// The recognizer's memory of the homography verifications of one query (used by the
// two-plane search, see HoughRecognizer::recognizeMatches()).
#ifndef OPENCV_RECOG3D_REMEMBERING_VERIFIER_HPP
#define OPENCV_RECOG3D_REMEMBERING_VERIFIER_HPP

#include "precomp.hpp"

namespace cv {
namespace recog3d {

/** The homography verifier as the two-plane search of one recognizeMatches() call sees
it: each outcome is remembered and a repeated verification returns it. The H1 of
overlapping clusters often has the same inliers, so the searches behind them mask the
same matches and verify the same candidate seeds in the same pool again. verify() is
deterministic, and within one call the keypoints (compared by address) and the
parameters do not change, so the answers are the ones a new verification would give.
Over whole runs (homography3d and its two pose variants) 9153 of these verifications
on strecha-dev were 7218 distinct ones, 5889 on kusvod2 4689 and 1188 on homogr 1137;
strecha-dev's fountain-P11 1-2 took 62 ms a query before, 45 ms after. */
class RememberingVerifier CV_FINAL : public HomographyHoughVerifier
{
public:
    explicit RememberingVerifier(const Ptr<HomographyHoughVerifier>& inner) : inner_(inner) {}

    Verification verify(const std::vector<KeyPoint>& q, const std::vector<KeyPoint>& t, const std::vector<DMatch>& m,
                        const std::vector<int>& seed, const Matx33d& seedTransform, Size trainSize,
                        Size querySize) const CV_OVERRIDE
    {
        const uint64 hash = poolHash(m);
        Pool* pool = 0;
        for (Pool& p : pools_)
            if (p.hash == hash && p.query == &q && p.train == &t && samePool(p.matches, m))
            {
                pool = &p;
                break;
            }
        if (!pool)
        {
            pools_.push_back(Pool{ hash, &q, &t, m, std::vector<Outcome>() });
            pool = &pools_.back();
        }
        for (const Outcome& o : pool->outcomes)
            if (o.seed == seed && o.seedTransform == seedTransform && o.trainSize == trainSize &&
                o.querySize == querySize)
                return o.result;
        const Verification r = inner_->verify(q, t, m, seed, seedTransform, trainSize, querySize);
        verifications_++;
        pool->outcomes.push_back(Outcome{ seed, seedTransform, trainSize, querySize, r });
        return r;
    }

    //! The verifications handed to the inner verifier (the others were repeats).
    int verifications() const { return verifications_; }

    double getSigma() const CV_OVERRIDE { return inner_->getSigma(); }
    void setSigma(double v) CV_OVERRIDE { inner_->setSigma(v); }
    double getInlierThreshold() const CV_OVERRIDE { return inner_->getInlierThreshold(); }
    void setInlierThreshold(double v) CV_OVERRIDE { inner_->setInlierThreshold(v); }
    double getScaleTolerance() const CV_OVERRIDE { return inner_->getScaleTolerance(); }
    void setScaleTolerance(double v) CV_OVERRIDE { inner_->setScaleTolerance(v); }
    double getOrientationTolerance() const CV_OVERRIDE { return inner_->getOrientationTolerance(); }
    void setOrientationTolerance(double v) CV_OVERRIDE { inner_->setOrientationTolerance(v); }
    int getMinInliers() const CV_OVERRIDE { return inner_->getMinInliers(); }
    void setMinInliers(int v) CV_OVERRIDE { inner_->setMinInliers(v); }
    double getAcceptFraction() const CV_OVERRIDE { return inner_->getAcceptFraction(); }
    void setAcceptFraction(double v) CV_OVERRIDE { inner_->setAcceptFraction(v); }
    int getMaxIterations() const CV_OVERRIDE { return inner_->getMaxIterations(); }
    void setMaxIterations(int v) CV_OVERRIDE { inner_->setMaxIterations(v); }
    int getMaxFitIterations() const CV_OVERRIDE { return inner_->getMaxFitIterations(); }
    void setMaxFitIterations(int v) CV_OVERRIDE { inner_->setMaxFitIterations(v); }
    double getMaxScaleChange() const CV_OVERRIDE { return inner_->getMaxScaleChange(); }
    void setMaxScaleChange(double v) CV_OVERRIDE { inner_->setMaxScaleChange(v); }
    int getMinVisible() const CV_OVERRIDE { return inner_->getMinVisible(); }
    void setMinVisible(int v) CV_OVERRIDE { inner_->setMinVisible(v); }
    int getRestartSupport() const CV_OVERRIDE { return inner_->getRestartSupport(); }
    void setRestartSupport(int v) CV_OVERRIDE { inner_->setRestartSupport(v); }

private:
    struct Outcome
    {
        std::vector<int> seed;
        Matx33d seedTransform;
        Size trainSize, querySize;
        Verification result;
    };
    struct Pool
    {
        uint64 hash;
        const std::vector<KeyPoint>* query;
        const std::vector<KeyPoint>* train;
        std::vector<DMatch> matches;
        std::vector<Outcome> outcomes;
    };

    static uint64 poolHash(const std::vector<DMatch>& m)
    {
        uint64 h = 14695981039346656037ull ^ m.size();
        for (const DMatch& d : m)
            h = (h ^ ((uint64)(uint32_t)d.queryIdx << 32 | (uint32_t)d.trainIdx)) * 1099511628211ull;
        return h;
    }
    static bool samePool(const std::vector<DMatch>& a, const std::vector<DMatch>& b)
    {
        if (a.size() != b.size())
            return false;
        for (size_t i = 0; i < a.size(); i++)
            if (a[i].queryIdx != b[i].queryIdx || a[i].trainIdx != b[i].trainIdx || a[i].imgIdx != b[i].imgIdx ||
                !(a[i].distance == b[i].distance))
                return false;
        return true;
    }

    Ptr<HomographyHoughVerifier> inner_;
    mutable std::vector<Pool> pools_;
    mutable int verifications_ = 0;
};

} // namespace recog3d
} // namespace cv

#endif
