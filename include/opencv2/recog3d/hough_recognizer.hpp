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
#include "opencv2/recog3d/roc_convex_hull.hpp"

namespace cv {

//! @addtogroup recog3d
//! @{

//! Verification mode of HoughRecognizer.
enum RecognitionMethod
{
    RECOG3D_LOWE = 0,          //!< Hough + iterative affine least squares (Lowe 2004; the paper's "SIFT")
    RECOG3D_HOMOGRAPHY = 1,    //!< Hough + HomographyHoughVerifier; accepted and undecided both detect
    RECOG3D_HOMOGRAPHY_3D = 2, //!< the paper's "SIFT + extension": accept on inlier fraction or on the 3D check
    RECOG3D_COMBINED = 3       //!< both verdicts from one pass, combined by the ROC hull (paper 3.3); the default
};

/** @brief The classifiers that one RECOG3D_COMBINED pass computes for every candidate
(Detection::classifierScores), whose ROC convex hull calibrate() fits (@cite Recog3D, 3.3). */
enum CombinedClassifier
{
    /** Strict candidates above lenient-only ones, each tier by Lowe's log-odds:
    L / (1 + L) with L = max(lenientScore, 0), plus 1 when strict. Scores every candidate; the
    default operating classifier. */
    COMBINED_TIERED = 0,
    COMBINED_LOWE = 1,        //!< Lowe's log10 odds, Detection::lenientScore; scores every candidate
    COMBINED_H1_INLIERS = 2,  //!< the inlier count of H1; scores the candidates whose H1 was not rejected
    COMBINED_H1_ACCEPTED = 3, //!< 1 where HomographyHoughVerifier accepted H1 (a single ROC point)
    COMBINED_STRICT = 4,      //!< 1 where the strict verdict supports the candidate (a single ROC point)
    COMBINED_NUM_CLASSIFIERS = 5
};

//! Which verdicts support a Detection (bits of Detection::support).
enum DetectionSupport
{
    DETECTION_LENIENT = 1, //!< Lowe's model accepts: P(m|f) >= AffineHoughVerifier's minProbability
    DETECTION_STRICT = 2   //!< H1 explains a large share of the view, or a second plane is 3D-consistent
};

/** @brief One recognized object instance. */
struct CV_EXPORTS_W_SIMPLE Detection
{
    CV_WRAP Detection() : view(-1), score(0.), probability(-1.), lenientScore(0.), support(0), numInliers(0),
        inlierFraction(0.), method(RECOG3D_LOWE), decision(VERIFY_REJECT), transform(Matx33d::eye()), has3D(false) {}
    CV_PROP_RW int view;          //!< training view index (-1: no detection, as calibrateDetections() takes it)
    CV_PROP_RW String label;      //!< label of the view
    /** Confidence, higher is better: Lowe's log-odds (RECOG3D_LOWE), or the inlier count of H1
    (RECOG3D_HOMOGRAPHY; RECOG3D_HOMOGRAPHY_3D adds the H2 inliers when the 3D check passed).
    RECOG3D_COMBINED: the operating classifier's score (classifierScores; by default COMBINED_TIERED,
    so in [0, 1) for lenient-only detections and in [1, 2) for strict ones). */
    CV_PROP_RW double score;
    /** RECOG3D_COMBINED after calibration: the probability that this detection's label is right,
    fitted on the calibration images (HoughRecognizer::calibrateCandidates()); -1 before. */
    CV_PROP_RW double probability;
    /** RECOG3D_COMBINED: this candidate's score under each CombinedClassifier, in that order; NaN
    where that classifier does not report it. Empty for the other methods. */
    CV_PROP_RW std::vector<double> classifierScores;
    /** Lowe's log10 odds of P(m|f) (AffineHoughVerifier): RECOG3D_LOWE, of the affinity;
    RECOG3D_COMBINED, of the better of the affinity and H1 (AffineHoughVerifier::evaluate()). */
    CV_PROP_RW double lenientScore;
    CV_PROP_RW int support;       //!< DetectionSupport bits (RECOG3D_COMBINED; 0 for the other methods)
    CV_PROP_RW int numInliers;    //!< inliers of the first transform (the size of `inliers`)
    CV_PROP_RW double inlierFraction; //!< Verification::inlierFraction of the first transform
    CV_PROP_RW int method;        //!< the RecognitionMethod that produced it
    CV_PROP_RW int decision;      //!< the VerificationDecision of the first transform
    CV_PROP_RW Matx33d transform; //!< query = transform * view (affinity or H1)
    CV_PROP_RW std::vector<DMatch> inliers; //!< inlier matches (imgIdx = view)
    CV_PROP_RW bool has3D;        //!< a second homography was found and evaluated
    CV_PROP_RW TwoPlaneResult geometry; //!< the two-plane result when has3D
};

/** @brief The rates of a recognizer's reports on labelled images: the one definition that
calibration and evaluation share.

Each image has at most one report (its best detection: a label and a score) and a true label
(empty: the image shows none of the trained objects, a negative). A report counts at a
threshold t when its score >= t. Then, over the images:
- TPR = positives whose report has their label / positives;
- FPR = negatives with a report / negatives;
- wrong-label rate = positives whose report has another label / positives.
A rate whose denominator is 0 is 0. */
struct CV_EXPORTS_W_SIMPLE RecognitionRates
{
    CV_WRAP RecognitionRates() : threshold(0.), positives(0), negatives(0), truePositives(0), falsePositives(0),
        wrongLabels(0), tpr(0.), fpr(0.), wrongLabelRate(0.) {}
    CV_PROP_RW double threshold; //!< reports with a score >= threshold count
    CV_PROP_RW int positives;    //!< images with a non-empty label
    CV_PROP_RW int negatives;    //!< images with an empty label
    CV_PROP_RW int truePositives;  //!< positives reported with their label
    CV_PROP_RW int falsePositives; //!< negatives with a report
    CV_PROP_RW int wrongLabels;    //!< positives reported with another label
    CV_PROP_RW double tpr;         //!< truePositives / positives
    CV_PROP_RW double fpr;         //!< falsePositives / negatives
    CV_PROP_RW double wrongLabelRate; //!< wrongLabels / positives
};

/** @brief RecognitionRates of every report.
@param reported per image, the label reported (empty: no report).
@param labels per image, its true label (empty: a negative).
Throws when the lengths differ. `threshold` is -DBL_MAX. */
CV_EXPORTS_W RecognitionRates recognitionRates(const std::vector<String>& reported, const std::vector<String>& labels);

/** @brief The ROC curve of the reports: RecognitionRates at each distinct score, highest first
(a threshold at each score in turn), so the last point counts every report.
@param reported per image, the label reported (empty: no report; its score is ignored).
@param scores per image, its report's score (not NaN where reported).
@param labels per image, its true label (empty: a negative).
Throws when the lengths differ or a reported score is NaN. No report gives an empty curve. */
CV_EXPORTS_W std::vector<RecognitionRates> recognitionRoc(const std::vector<String>& reported,
                                                          const std::vector<double>& scores,
                                                          const std::vector<String>& labels);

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
- RECOG3D_COMBINED (default): every cluster gets both verdicts in one pass. The lenient
  one is Lowe's probability model on the better of the affinity and H1; the strict one is
  RECOG3D_HOMOGRAPHY_3D's. A cluster that either supports is a candidate, and carries the score
  of every CombinedClassifier (Detection::classifierScores). An operating point, a classifier
  and a threshold on its score, decides: the candidates it scores at or above the threshold
  are returned, ranked by that score. calibrate() chooses the operating point on labelled
  validation images by the ROC convex hull of all the classifiers and Eq. 8 of @cite Recog3D,
  and fits the probability that a detection is right. Without calibration the operating point
  is COMBINED_TIERED at 0: every candidate, that is Lowe's acceptance plus the strict
  detections, strict ones first.

Clusters whose matches are mostly explained by an earlier detection of the same
view are skipped, and a detection's inliers leave the pool, so several instances
of one object can be found. At most `maxClusters` clusters are verified per query.
recognize() is const and thread-safe once trained (for matchers, see ViewDatabase). addView(),
train() and the database's removeView() and removeLabel() may run while other threads
recognize: each query sees the database before or after such a change, never in between
(the change waits for the queries under way). With a FAISS index an added view is searched at
once; with the default kd-tree the database is untrained until train(), and queries meanwhile
throw. The other setters are not synchronised with queries: set them before querying.
read() (and so load()) has the strong guarantee: a model that fails to validate leaves the
recognizer as it was.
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
    that is converted here. The model stores its detector's name, and its parameters only when
    Feature2D::write() gives them (AKAZE; not SIFT, ORB or BRISK in OpenCV 4.6): pass the
    detector the model was trained with to keep its parameters. A detector of another name is
    refused. Everything else is stored: the method, operating point and probabilities, ambiguity ratio, every stage's
    parameters, the views and the global and per-view intrinsics. The data file that save() put
    beside the model is read from the model's folder (see save()); a model whose data file is
    missing, damaged, cut or another save's is refused. Models of earlier formats load too (their
    views inside the model; format 5's FAISS index in `filename.<token>.faiss`). Algorithm::load()
    and read(), which do not know the model's folder, look for the data file in the working
    directory, then where save() wrote it.
    @param filepath the model file.
    @param features detector/extractor for queries, kept as given (empty: the model's detector,
    with its stored parameters or the defaults).
    @param matcher descriptor matcher, as in create().
    @param nodeName the model's node (empty: the first top-level node, as save() writes it).
    @param mapIndex false (the default): the data file is read into memory whole and checked
    against its checksum. true: the lists of a FAISS inverted file (an "IVF" index, float or
    binary) are memory-mapped read-only from the data file instead, so that load() reads only
    the views' keypoints (and the index's coarse quantiser), and processes that load the same
    model share the lists' pages, which come in as queries touch them. The rest of the data file
    is checked against its checksum as before; the mapped bytes are checked for their structure
    only (a damaged list gives other neighbours, or a cv::Exception from match(), never a crash).
    The data file must stay as it is while mapped: save() writes a new one and only unlinks
    the previous, which a mapping outlives. The first view added copies the lists into memory
    (addView() then takes seconds for a large index), and save() copies the mapped bytes as they
    are. Other engines, and models saved without the checksum this needs, are read whole;
    ViewDatabase::isIndexMapped() tells. */
    CV_WRAP static Ptr<HoughRecognizer> load(const String& filepath, const Ptr<Feature2D>& features = Ptr<Feature2D>(),
                                             const Ptr<DescriptorMatcher>& matcher = Ptr<DescriptorMatcher>(),
                                             const String& nodeName = String(), bool mapIndex = false);
    /** @brief Saves the recognizer (the format follows the extension, as in Algorithm::save()),
    atomically: the model is written to a file beside `filename`, read back, and only then
    renamed over it, so a save that fails part-way (an exception from a stage's write(), an
    unwritable or full disk, a file that does not read back) throws cv::Exception, removes its
    partial file and leaves a previous model at `filename` as it was. The views' keypoints and
    descriptors, and a FAISS index (ViewDatabase::setIndex()) in FAISS's format, go as bytes to a
    data file beside the model, `filename.<token>.data` (the model names it and holds its
    checksum), rather than as numbers in the model's text: a new token each save, so a previous
    model keeps its own data file until the new model replaces it; then the data files of the
    models it replaced are removed. The data file is in the machine's byte order. Copy or move
    the two files together. Hides Algorithm::save(), which a call through Ptr<Algorithm> still
    reaches (it writes in place, everything inside the model). */
    CV_WRAP void save(const String& filename) const;
    //! The same as load(), from the contents of a model file held in memory; a data file that
    //! the model names is looked for in the working directory, then where save() wrote it.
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

    //! The RecognitionMethod in use (default RECOG3D_COMBINED).
    CV_WRAP virtual int getMethod() const = 0;
    //! Selects the RecognitionMethod; throws for another value.
    CV_WRAP virtual void setMethod(int method) = 0;
    /** @brief RECOG3D_COMBINED: the operating classifier (a CombinedClassifier), whose score ranks the
    detections and is compared with the operating threshold. Default COMBINED_TIERED. */
    CV_WRAP virtual int getOperatingClassifier() const = 0;
    /** Sets the operating classifier; throws for a value that is not a CombinedClassifier. Another
    classifier than the current one drops the calibrated probabilities (Detection::probability is
    then -1). */
    CV_WRAP virtual void setOperatingClassifier(int classifier) = 0;
    /** @brief RECOG3D_COMBINED: detections whose operating classifier's score is below this are not returned.
    Default 0 (with COMBINED_TIERED: every candidate, lenient or strict; values in [1, 2) keep strict
    detections only); -DBL_MAX returns every candidate the operating classifier scores (for ROC
    sweeps: with COMBINED_TIERED, every candidate). */
    CV_WRAP virtual double getOperatingThreshold() const = 0;
    //! Sets the RECOG3D_COMBINED operating threshold (not NaN); keeps the classifier and the probabilities.
    CV_WRAP virtual void setOperatingThreshold(double threshold) = 0;

    /** @brief Applies the operating point to one image's RECOG3D_COMBINED candidates, as recognize() does
    after its pass: keeps those whose operating classifier's score is at least the threshold, sets
    Detection::score to that score and Detection::probability to its calibrated probability (-1
    uncalibrated), and ranks them by score (stably). So candidates from recognize() at threshold
    -DBL_MAX with COMBINED_TIERED give what recognize() would give at any operating point. A
    detection without classifierScores counts for COMBINED_TIERED with its score, and for no
    other classifier. */
    CV_WRAP virtual void applyOperatingPoint(CV_IN_OUT std::vector<Detection>& candidates) const = 0;

    /** @brief Calibrates RECOG3D_COMBINED's operating point on labelled images (@cite Provost01,
    section 3.3 of @cite Recog3D).
    For each CombinedClassifier, each image's report is its candidate of highest score under that
    classifier (the first of equals), and the ROC curve of those reports (recognitionRoc(): TPR,
    and FPR over the negatives) goes into one RocConvexHull. The optimal hull vertex for the slope
    m = costRatio * negatives / positives (Eq. 8) gives the classifier and threshold; where m
    equals an edge's slope the vertex of lower FPR is taken (both ends and every mixture of them
    cost the same, so no coin toss is needed). The hull's corner (1, 1), "always", is no classifier
    here (an image without a candidate cannot be reported): where it would be optimal, the
    achievable point of highest TPR - m FPR is taken. The threshold is placed halfway between the
    vertex's score and the classifier's next lower report score; with none lower, at the vertex's
    score (no extrapolation below what calibration saw); the corner (0, 0) gives DBL_MAX (nothing is
    returned).
    Then Detection::probability is fitted by isotonic regression of "the report is right" on the
    chosen classifier's score over every image's report (piecewise linear between the pooled
    blocks, so it is non-decreasing in the score and the ranking is unchanged). The classifier,
    threshold and probabilities are stored with the model (save()).
    @param candidates per calibration image, its candidates: recognize() at COMBINED_TIERED and
    threshold -DBL_MAX (or applyOperatingPoint() of those), empty for none.
    @param labels per image, its true label (empty: shows none of the trained objects).
    @param costRatio C_fp / C_fn, > 0: the cost of a report on a negative against a miss (a wrong
    label counts as a miss).
    @return the chosen hull point: `first` (weightFirst = 1) names the classifier and holds the
    stored threshold; `fpr` and `tpr` are the rates recognitionRates() gives on these images at it.
    Throws when the lengths differ, no label is non-empty, a score is NaN, or costRatio is not
    positive and finite; the recognizer is then unchanged. */
    virtual RocOperatingPoint calibrateCandidates(const std::vector<std::vector<Detection> >& candidates,
                                                  const std::vector<String>& labels, double costRatio = 1.) = 0;
    /** @brief calibrateCandidates() with one candidate per image, its best (a Detection with view = -1
    for none). Such a candidate is each classifier's report where it scores it. */
    CV_WRAP virtual RocOperatingPoint calibrateDetections(const std::vector<Detection>& best,
                                                          const std::vector<String>& labels,
                                                          double costRatio = 1.) = 0;
    /** @brief calibrateCandidates() on images: each one is recognized with RECOG3D_COMBINED
    (the method in use does not matter, and is kept). Images must be non-empty 8-bit images. */
    CV_WRAP virtual RocOperatingPoint calibrate(InputArrayOfArrays images, const std::vector<String>& labels,
                                                double costRatio = 1.) = 0;

    /** @brief The object-level ratio test: Lowe's ratio test lifted from keypoints to objects.
    A detection is dropped when a detection of another label overlaps it (the two views'
    rectangles, mapped into the query by their transforms, share at least a fifth of the
    smaller one's area) with at least `ratio` times its inliers. So one label explains a
    query region: the weaker of two overlapping labels always goes, and both go when they are
    within the ratio, an ambiguous region giving no detection instead of a confident wrong
    label (sibling products that share their artwork). Detections of one label, and ones whose
    outline maps to infinity, are never compared. Applies to every method, before
    RECOG3D_COMBINED's operating threshold (and so to calibrate()). Default 0: off. 0.8 is
    the keypoint ratio test's value; doc/results.md shows its effect on every dev set. */
    CV_WRAP virtual double getAmbiguityRatio() const = 0;
    //! Sets the object-level ratio: 0 (off) or in (0, 1]; throws for another value.
    CV_WRAP virtual void setAmbiguityRatio(double ratio) = 0;
    //! Cap on the Hough clusters verified per query, in vote order (default 200).
    CV_WRAP virtual int getMaxClusters() const = 0;
    //! Sets the cap on the clusters verified per query (>= 1).
    CV_WRAP virtual void setMaxClusters(int n) = 0;
    /** Intrinsics used for the pose of 3D-verified detections (none set: no pose). One K for
    every camera; setViewIntrinsics() overrides it for one training view. */
    CV_WRAP virtual void setIntrinsics(const Matx33d& K) = 0;
    /** Sets the intrinsics of one training view's camera (stored with the model); the query's
    are those of setIntrinsics() when set, else these. Throws for a view out of range or a
    non-finite or singular K. */
    CV_WRAP virtual void setViewIntrinsics(int view, const Matx33d& K) = 0;

    //! The training views and the matcher (shared, not a copy).
    CV_WRAP virtual Ptr<ViewDatabase> getDatabase() const = 0;
    //! The Hough transform stage (shared, not a copy).
    CV_WRAP virtual Ptr<SimilarityHough> getHough() const = 0;
    //! The verifier of RECOG3D_LOWE (shared, not a copy); its tolerances are half of getHough()'s bins.
    CV_WRAP virtual Ptr<AffineHoughVerifier> getAffineVerifier() const = 0;
    //! The verifier of H1 and H2 in the homography modes (shared, not a copy).
    CV_WRAP virtual Ptr<HomographyHoughVerifier> getHomographyVerifier() const = 0;
    //! The 3D check of RECOG3D_HOMOGRAPHY_3D and RECOG3D_COMBINED (shared, not a copy).
    CV_WRAP virtual Ptr<TwoPlaneEpipolarConsistency> getTwoPlane() const = 0;

    //! The node name of this algorithm in files written by Algorithm::save().
    String getDefaultName() const CV_OVERRIDE { return "Recog3D_HoughRecognizer"; }
};

//! @}

} // namespace cv

#endif
