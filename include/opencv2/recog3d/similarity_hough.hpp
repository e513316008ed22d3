// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#ifndef OPENCV_RECOG3D_SIMILARITY_HOUGH_HPP
#define OPENCV_RECOG3D_SIMILARITY_HOUGH_HPP

#include "opencv2/core.hpp"

namespace cv {

//! @addtogroup recog3d
//! @{

/** @brief One Hough bin that collected enough votes.

`bin` = (x, y, log-scale, orientation) bin indices; `similarity` is the bin-centre
similarity S_b of Eq. 1 of @cite Recog3D (query = S_b * train); `matches` index
the match list given to SimilarityHough::cluster(), sorted ascending.
*/
struct CV_EXPORTS_W_SIMPLE HoughCluster
{
    CV_WRAP HoughCluster() : view(-1), similarity(Matx33d::eye()) {}
    //! training view of the cluster
    CV_PROP_RW int view;
    //! bin indices (x, y, log-scale, orientation)
    CV_PROP_RW Vec4i bin;
    //! bin-centre similarity S_b (Eq. 1), query = S_b * train
    CV_PROP_RW Matx33d similarity;
    //! indices into the match list given to cluster(), ascending
    CV_PROP_RW std::vector<int> matches;
};

/** @brief Lowe's 4D Hough transform over similarity transforms @cite Lowe04 (section 7.3).

Each match (query keypoint q, view keypoint t) predicts a similarity: scale
q.size / t.size, rotation q.angle - t.angle and the position of the view
image's centre. Bins are `orientationBin` degrees wide (orientation wraps), a
factor `scaleBin` in scale, and `locationBin` x the view's larger dimension x
the bin's scale in location. Every match votes into the two nearest bins of
each dimension (16 bins). Bins with at least `minVotes` distinct matches are
returned, most votes first (ties broken by view, then bin index, so the order is
deterministic).

Match convention: DMatch::imgIdx is the view, trainIdx the view keypoint,
queryIdx the query keypoint (as ViewDatabase::match() produces). Matches whose
keypoints have a non-positive or non-finite size, angle or position are skipped.
*/
class CV_EXPORTS_W SimilarityHough : public Algorithm
{
public:
    /** @param orientationBin orientation bin width, degrees (divides 360).
    @param scaleBin scale factor of one bin.
    @param locationBin location bin width, fraction of the view's larger side.
    @param minVotes fewest distinct matches of a returned bin. */
    CV_WRAP static Ptr<SimilarityHough> create(double orientationBin = 30., double scaleBin = 2.,
                                               double locationBin = 0.25, int minVotes = 3);

    /** @brief Votes and extracts the clusters.
    @param queryKeypoints keypoints of the query image.
    @param matches matches as described above.
    @param viewKeypoints keypoints of each view, indexed by DMatch::imgIdx.
    @param viewSizes image size of each view.
    @param clusters output, most votes first. Whatever it held is replaced; a vector reused
    from call to call keeps its elements' match-list capacity, so a loop over queries stops
    allocating per cluster once it has grown. On an exception it is left empty. */
    CV_WRAP virtual void cluster(const std::vector<KeyPoint>& queryKeypoints, const std::vector<DMatch>& matches,
                                 const std::vector<std::vector<KeyPoint> >& viewKeypoints,
                                 const std::vector<Size>& viewSizes,
                                 CV_OUT std::vector<HoughCluster>& clusters) const = 0;

    //! Width of an orientation bin, degrees (default: create()).
    CV_WRAP virtual double getOrientationBin() const = 0;
    //! Sets the orientation bin width: degrees in (0, 180] that divide 360.
    CV_WRAP virtual void setOrientationBin(double degrees) = 0;
    //! Scale factor spanned by one scale bin (default: create()).
    CV_WRAP virtual double getScaleBin() const = 0;
    //! Sets the scale factor of one bin (> 1).
    CV_WRAP virtual void setScaleBin(double factor) = 0;
    //! Location bin width as a fraction of the view's larger side (times the bin's scale; default: create()).
    CV_WRAP virtual double getLocationBin() const = 0;
    //! Sets the location bin width fraction (> 0).
    CV_WRAP virtual void setLocationBin(double fraction) = 0;
    //! Fewest distinct matches of a returned bin (default: create()).
    CV_WRAP virtual int getMinVotes() const = 0;
    //! Sets the fewest distinct matches of a returned bin (>= 1).
    CV_WRAP virtual void setMinVotes(int votes) = 0;
    /** Cap on the bins one view may open in one cluster() call, default 200000 (a 640x480
    query with 2000 matches opens at most 32000). Once a view is full its matches vote only
    into its existing bins, and a warning gives the number of dropped votes. */
    CV_WRAP virtual int getMaxBinsPerView() const = 0;
    //! Sets the cap on the bins one view may open (>= 1); see getMaxBinsPerView().
    CV_WRAP virtual void setMaxBinsPerView(int n) = 0;

    //! The node name of this algorithm in files written by Algorithm::save().
    String getDefaultName() const CV_OVERRIDE { return "Recog3D_SimilarityHough"; }
};

//! @}

} // namespace cv

#endif
