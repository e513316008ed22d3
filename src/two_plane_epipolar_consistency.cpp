// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// TwoPlaneEpipolarConsistency: the parameters of the three parts of two_plane.hpp, and
// their composition.
#include "precomp.hpp"
#include "geometry.hpp"
#include "persistence.hpp"
#include "two_plane.hpp"

#include <opencv2/core/utils/logger.hpp>

namespace cv {
namespace {

using namespace recog3d;

// 2: maxRelativeError, robustSecondSeed (a format-1 node loads with their defaults).
const int kFormatVersion = 2;

/** Stand-ins for missing points: a 3 x 3 grid over the view, once mapped by H1 and once by
H2, so that the normalisation (and so Eq. 7) does not depend on whether points were given. */
void viewGridPoints(const Matx33d& H1, const Matx33d& H2, Size trainSize, std::vector<Point2d>& p1,
                    std::vector<Point2d>& p2)
{
    for (int k = 0; k < 2; k++)
        for (int y = 0; y < 3; y++)
            for (int x = 0; x < 3; x++)
            {
                const Point2d a(x * (trainSize.width - 1) * 0.5, y * (trainSize.height - 1) * 0.5);
                Point2d b;
                if (!project(k == 0 ? H1 : H2, a, b))
                    continue;
                p1.push_back(a);
                p2.push_back(b);
            }
}

//! Nx2 or N x 1 x 2-channel CV_32F / CV_64F points as Point2d.
void toPoints(InputArray in, std::vector<Point2d>& out)
{
    out.clear();
    if (in.empty())
        return;
    Mat m = in.getMat();
    CV_Check(m.depth(), m.depth() == CV_32F || m.depth() == CV_64F, "points must be CV_32F or CV_64F");
    Mat d;
    m.convertTo(d, CV_64F);
    if (d.channels() == 2)
        d = d.reshape(1, (int)d.total());
    CV_Check(d.cols, d.cols == 2, "points must be Nx2 or N x 1 x 2-channel");
    out.resize(d.rows);
    for (int i = 0; i < d.rows; i++)
        out[i] = Point2d(d.at<double>(i, 0), d.at<double>(i, 1));
}

// The parameters, as RECOG3D_PERSISTED_PARAMETERS takes them.
#define RECOG3D_TWO_PLANE_PARAMETERS(CHECKED, OWN)                                                           \
    OWN(bool, SecondPlaneSearch, secondPlaneSearch_, setSecondPlaneSearch)                                   \
    CHECKED(double, MaxError, maxError_, value > 0, "maxError must be positive")                             \
    CHECKED(double, MaxRelativeError, maxRelativeError_, value > 0, "maxRelativeError must be positive")     \
    OWN(bool, RobustSecondSeed, robustSecondSeed_, setRobustSecondSeed)                                      \
    CHECKED(double, MinEigenGap, minEigenGap_, value >= 0, "minEigenGap must be >= 0")                       \
    CHECKED(int, MaxSecondClusters, maxSecondClusters_, value >= 0, "maxSecondClusters must be >= 0")        \
    CHECKED(double, MaskRadius, maskRadius_, value >= 0, "maskRadius must be >= 0")                          \
    OWN(int, PoseRefinement, poseRefinement_, setPoseRefinementOfModel)

class TwoPlaneEpipolarConsistencyImpl CV_FINAL : public TwoPlaneEpipolarConsistency
{
public:
    TwoPlaneEpipolarConsistencyImpl(double maxError, double minEigenGap, int maxSecondClusters, double maskRadius,
                                    double maxRelativeError)
    {
        setMaxError(maxError);
        setMaxRelativeError(maxRelativeError);
        setMinEigenGap(minEigenGap);
        setMaxSecondClusters(maxSecondClusters);
        setMaskRadius(maskRadius);
    }

    TwoPlaneResult evaluate(const Matx33d& H1, const Matx33d& H2, InputArray points1, InputArray points2,
                            Size trainSize) const CV_OVERRIDE
    {
        std::vector<Point2d> p1, p2;
        toPoints(points1, p1);
        toPoints(points2, p2);
        CV_CheckEQ(p1.size(), p2.size(), "points1 and points2 must have the same length");
        if (p1.empty() && hasArea(trainSize))
            viewGridPoints(H1, H2, trainSize, p1, p2);
        return checkTwoPlanes(H1, H2, p1, p2, thresholds());
    }

    TwoPlaneResult verify(const std::vector<KeyPoint>& queryKeypoints, const std::vector<KeyPoint>& trainKeypoints,
                          const std::vector<DMatch>& matches, const Verification& first,
                          const std::vector<std::vector<int> >& candidates, const Ptr<HomographyHoughVerifier>& verifier,
                          Size trainSize, Size querySize) const CV_OVERRIDE
    {
        CV_Assert(verifier);
        if (!secondPlaneSearch_)
        {
            TwoPlaneResult none;
            none.H1 = first.transform;
            none.flags = TWO_PLANE_NO_SECOND;
            return none;
        }
        return searchSecondPlane(queryKeypoints, trainKeypoints, matches, first, candidates, *verifier, trainSize,
                                 querySize, SecondPlaneSearch{ maxSecondClusters_, maskRadius_, robustSecondSeed_ },
                                 thresholds());
    }

    bool computePose(TwoPlaneResult& result, const Matx33d& K1, const Matx33d& K2, InputArray points1,
                     InputArray points2) const CV_OVERRIDE
    {
        std::vector<Point2d> p1, p2;
        toPoints(points1, p1);
        toPoints(points2, p2);
        return computeRelativePose(result, K1, K2, p1, p2, poseRefinement_);
    }

    int getPoseRefinement() const CV_OVERRIDE { return poseRefinement_; }
    void setPoseRefinement(int method) CV_OVERRIDE
    {
        CV_Check(method, method >= POSE_REFINE_NONE && method <= POSE_REFINE_OPENGV,
                 "poseRefinement must be POSE_REFINE_NONE, POSE_REFINE_CERES or POSE_REFINE_OPENGV");
        if (!isPoseRefinementAvailable(method))
            CV_Error(Error::StsNotImplemented, method == POSE_REFINE_CERES
                                                   ? "recog3d was built without Ceres (POSE_REFINE_CERES)"
                                                   : "recog3d was built without OpenGV (POSE_REFINE_OPENGV)");
        poseRefinement_ = method;
    }

    bool getSecondPlaneSearch() const CV_OVERRIDE { return secondPlaneSearch_; }
    void setSecondPlaneSearch(bool on) CV_OVERRIDE { secondPlaneSearch_ = on; }
    bool getRobustSecondSeed() const CV_OVERRIDE { return robustSecondSeed_; }
    void setRobustSecondSeed(bool on) CV_OVERRIDE { robustSecondSeed_ = on; }

    RECOG3D_PERSISTED_PARAMETERS(RECOG3D_TWO_PLANE_PARAMETERS, kFormatVersion)

private:
    //! A model's pose refinement: one that this build lacks falls back to none, with a warning.
    void setPoseRefinementOfModel(int method)
    {
        if (method != POSE_REFINE_NONE && method >= 0 && method <= POSE_REFINE_OPENGV &&
            !isPoseRefinementAvailable(method))
        {
            CV_LOG_WARNING(NULL, "recog3d: the model asks for pose refinement " << method
                                 << ", which this build lacks; using POSE_REFINE_NONE");
            method = POSE_REFINE_NONE;
        }
        setPoseRefinement(method);
    }

    TwoPlaneThresholds thresholds() const { return TwoPlaneThresholds{ maxError_, maxRelativeError_, minEigenGap_ }; }

    // Set by the constructor from create(), where their defaults are. Why maxRelativeError is
    // 0.3: the 10th percentile of structureless near-identity pairs (0.29-0.35 at every
    // parallax); the true pairs of real scenes reach 0.24 (doc/notes.md).
    double maxError_, maxRelativeError_, minEigenGap_;
    int maxSecondClusters_;
    double maskRadius_;
    // Not in create().
    int poseRefinement_ = POSE_REFINE_NONE;
    bool robustSecondSeed_ = true;
    bool secondPlaneSearch_ = true;
};

} // namespace

bool TwoPlaneEpipolarConsistency::isPoseRefinementAvailable(int method)
{
    switch (method)
    {
    case POSE_REFINE_NONE:
        return true;
#ifdef HAVE_CERES
    case POSE_REFINE_CERES:
        return true;
#endif
#ifdef HAVE_OPENGV
    case POSE_REFINE_OPENGV:
        return true;
#endif
    default:
        return false;
    }
}

Ptr<TwoPlaneEpipolarConsistency> TwoPlaneEpipolarConsistency::create(double maxError, double minEigenGap,
                                                                     int maxSecondClusters, double maskRadius,
                                                                     double maxRelativeError)
{
    return makePtr<TwoPlaneEpipolarConsistencyImpl>(maxError, minEigenGap, maxSecondClusters, maskRadius,
                                                    maxRelativeError);
}

} // namespace cv
