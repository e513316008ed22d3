// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#ifndef OPENCV_RECOG3D_HOUGH_RECOGNIZER_HPP
#define OPENCV_RECOG3D_HOUGH_RECOGNIZER_HPP

#include "opencv2/core.hpp"
#include "opencv2/features2d.hpp"
#include "opencv2/recog3d/view_database.hpp"
#include "opencv2/recog3d/similarity_hough.hpp"
#include "opencv2/recog3d/affine_hough_verifier.hpp"
#include "opencv2/recog3d/homography_hough_verifier.hpp"
#include "opencv2/recog3d/two_plane_epipolar_consistency.hpp"

namespace cv {

//! @addtogroup recog3d
//! @{

//! Verification mode of HoughRecognizer.
enum RecognitionMethod
{
    RECOG3D_LOWE = 0,          //!< Hough + iterative affine least squares (Lowe 2004; the paper's "SIFT")
    RECOG3D_HOMOGRAPHY = 1,    //!< Hough + HomographyHoughVerifier; accepted and undecided both detect
    RECOG3D_HOMOGRAPHY_3D = 2  //!< the paper's "SIFT + extension": accept on inlier fraction or on the 3D check
};

/** @brief One recognized object instance. */
struct CV_EXPORTS_W_SIMPLE Detection
{
    CV_WRAP Detection() : view(-1), score(0.), numInliers(0), inlierFraction(0.), method(RECOG3D_LOWE),
        decision(VERIFY_REJECT), transform(Matx33d::eye()), has3D(false) {}
    CV_PROP_RW int view;          //!< training view index
    CV_PROP_RW String label;      //!< label of the view
    /** Confidence, higher is better: Lowe's log-odds (RECOG3D_LOWE), or the inlier count of H1
    (RECOG3D_HOMOGRAPHY; RECOG3D_HOMOGRAPHY_3D adds the H2 inliers when the 3D check passed). */
    CV_PROP_RW double score;
    CV_PROP_RW int numInliers;    //!< inliers of the first transform (the size of `inliers`)
    CV_PROP_RW double inlierFraction; //!< Verification::inlierFraction of the first transform
    CV_PROP_RW int method;        //!< the RecognitionMethod that produced it
    CV_PROP_RW int decision;      //!< the VerificationDecision of the first transform
    CV_PROP_RW Matx33d transform; //!< query = transform * view (affinity or H1)
    CV_PROP_RW std::vector<DMatch> inliers; //!< inlier matches (imgIdx = view)
    CV_PROP_RW bool has3D;        //!< a second homography was found and evaluated
    CV_PROP_RW TwoPlaneResult geometry; //!< the two-plane result when has3D
};

/** @brief Lowe's SIFT recognizer @cite Lowe04 with the extensions of @cite Recog3D.

Composes ViewDatabase (matching), SimilarityHough (voting) and one verifier per
cluster, in vote order:
- RECOG3D_LOWE: AffineHoughVerifier; detections are the accepted clusters.
- RECOG3D_HOMOGRAPHY: HomographyHoughVerifier; accepted and undecided clusters detect.
- RECOG3D_HOMOGRAPHY_3D: accepted clusters detect; undecided ones detect only when
  TwoPlaneEpipolarConsistency finds a second homography in a further cluster of the
  same view and the pair is consistent. When intrinsics are set for the view,
  accepted clusters get the same second-plane search, for their pose only: its
  outcome does not change their acceptance.

Clusters whose matches are mostly explained by an earlier detection of the same
view are skipped, and a detection's inliers leave the pool, so several instances
of one object can be found. At most `maxClusters` clusters are verified per query.
recognize() is const and thread-safe once trained.
*/
class CV_EXPORTS_W HoughRecognizer : public Algorithm
{
public:
    /** @param features detector/extractor (default SIFT).
    @param matcher descriptor matcher (default: fits the descriptor type). */
    CV_WRAP static Ptr<HoughRecognizer> create(const Ptr<Feature2D>& features = Ptr<Feature2D>(),
                                               const Ptr<DescriptorMatcher>& matcher = Ptr<DescriptorMatcher>());

    /** @brief Loads a recognizer saved with save() (YAML, JSON or XML, optionally .gz).
    Unlike Algorithm::load(), every failure is a cv::Exception naming the file: OpenCV 4.6's
    FileStorage parser throws std::length_error on some corrupt files (found by fuzzing), and
    that is converted here. The feature type is not stored: pass the one the model was trained
    with (default SIFT), and a matcher if not the default.
    @param filepath the model file.
    @param features detector/extractor for queries, as in create().
    @param matcher descriptor matcher, as in create().
    @param nodeName the model's node (empty: the first top-level node, as save() writes it). */
    CV_WRAP static Ptr<HoughRecognizer> load(const String& filepath, const Ptr<Feature2D>& features = Ptr<Feature2D>(),
                                             const Ptr<DescriptorMatcher>& matcher = Ptr<DescriptorMatcher>(),
                                             const String& nodeName = String());
    //! The same as load(), from the contents of a model file held in memory.
    CV_WRAP static Ptr<HoughRecognizer> loadFromString(const String& model,
                                                       const Ptr<Feature2D>& features = Ptr<Feature2D>(),
                                                       const Ptr<DescriptorMatcher>& matcher = Ptr<DescriptorMatcher>(),
                                                       const String& nodeName = String());

    //! Adds a training view from an image; returns its index.
    CV_WRAP virtual int addView(InputArray image, const String& label) = 0;
    //! Adds a training view from features; returns its index.
    CV_WRAP virtual int addViewFeatures(const std::vector<KeyPoint>& keypoints, InputArray descriptors,
                                        const String& label, Size imageSize) = 0;
    //! Builds the matching index.
    CV_WRAP virtual void train() = 0;

    //! Recognizes objects in an image; detections sorted by score (highest first).
    CV_WRAP virtual void recognize(InputArray image, CV_OUT std::vector<Detection>& detections) const = 0;
    //! Recognizes objects from precomputed query features.
    CV_WRAP virtual void recognizeFeatures(const std::vector<KeyPoint>& keypoints, InputArray descriptors,
                                           Size imageSize, CV_OUT std::vector<Detection>& detections) const = 0;
    /** @brief The last stage alone: verification of given matches (as ViewDatabase::match() returns)
    with the current method. Lets callers time or reuse matching separately. */
    CV_WRAP virtual void recognizeMatches(const std::vector<KeyPoint>& keypoints, const std::vector<DMatch>& matches,
                                          Size imageSize, CV_OUT std::vector<Detection>& detections) const = 0;

    //! The RecognitionMethod in use (default RECOG3D_HOMOGRAPHY_3D).
    CV_WRAP virtual int getMethod() const = 0;
    //! Selects the RecognitionMethod; throws for another value.
    CV_WRAP virtual void setMethod(int method) = 0;
    //! Cap on the Hough clusters verified per query, in vote order.
    CV_WRAP virtual int getMaxClusters() const = 0;
    //! Sets the cap on the clusters verified per query (>= 1).
    CV_WRAP virtual void setMaxClusters(int n) = 0;
    /** Intrinsics used for the pose of 3D-verified detections (none set: no pose). One K for
    every camera; setViewIntrinsics() overrides it for one training view. */
    CV_WRAP virtual void setIntrinsics(const Matx33d& K) = 0;
    //! Sets the intrinsics of one training view's camera; the query's are those of setIntrinsics() when set, else these.
    CV_WRAP virtual void setViewIntrinsics(int view, const Matx33d& K) = 0;

    //! The training views and the matcher (shared, not a copy).
    CV_WRAP virtual Ptr<ViewDatabase> getDatabase() const = 0;
    //! The Hough transform stage (shared, not a copy).
    CV_WRAP virtual Ptr<SimilarityHough> getHough() const = 0;
    //! The verifier of RECOG3D_LOWE (shared, not a copy).
    CV_WRAP virtual Ptr<AffineHoughVerifier> getAffineVerifier() const = 0;
    //! The verifier of H1 and H2 in the homography modes (shared, not a copy).
    CV_WRAP virtual Ptr<HomographyHoughVerifier> getHomographyVerifier() const = 0;
    //! The 3D check of RECOG3D_HOMOGRAPHY_3D (shared, not a copy).
    CV_WRAP virtual Ptr<TwoPlaneEpipolarConsistency> getTwoPlane() const = 0;

    //! The node name of this algorithm in files written by Algorithm::save().
    String getDefaultName() const CV_OVERRIDE { return "Recog3D_HoughRecognizer"; }
};

//! @}

} // namespace cv

#endif
