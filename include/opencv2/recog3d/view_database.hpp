// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#ifndef OPENCV_RECOG3D_VIEW_DATABASE_HPP
#define OPENCV_RECOG3D_VIEW_DATABASE_HPP

#include "opencv2/core.hpp"
#include "opencv2/features2d.hpp"

namespace cv {

//! @addtogroup recog3d
//! @{

/** @brief Training views and the kNN matching of a query against all of them.

Each view is an image's keypoints and descriptors with a label (several views may
share a label: several views of one object). match() runs a kNN query of every
query descriptor against all views at once and keeps a match when it passes
Lowe's ratio test @cite Lowe04 against the nearest neighbour that carries a
*different label*: a second neighbour from another view of the same object is no
evidence against the match. When none of the k neighbours has another label (for
example a single-label database), the ordinary second-neighbour test is used.

Optionally (setDistinctiveness(), off by default) the test also runs on the training
side, against confusing features in the spirit of Knopp et al. (2010) and Turcot & Lowe
(2009): train() finds, for each training keypoint, its distance to the nearest
descriptor of another label among its k neighbours in the database, and a match to it is
kept only when the query descriptor is closer to it than `distinctiveness` times that
distance. Artwork that sibling products share (logos, brand bands, nutrition tables) has
close neighbours under other labels, so it stops matching; a keypoint without another label
among its k neighbours is always distinctive.

Matches come back as DMatch with `imgIdx` = view index, `trainIdx` = keypoint of
that view, `queryIdx` = query keypoint.

The default matcher fits the descriptor type: a FLANN kd-tree for float
descriptors; for binary ones a brute-force matcher with the detector's defaultNorm()
(NORM_HAMMING2 for ORB with WTA_K 3 or 4) when the detector computes descriptors of
the trained width, else NORM_HAMMING. The kd-tree (4 randomised trees,
64 checks: what FlannBasedMatcher(KDTreeIndexParams(4), SearchParams(64)) returns) is
built by the database on its own storage: train() moves the views' descriptors into
one matrix that the index points into, so the database holds them once (about 1.6x
the raw descriptors with the index; a FlannBasedMatcher would hold two more copies).
It is built with a fixed seed (FLANN draws from cv::theRNG(), which is saved and
restored around it) so that training is repeatable. match() searches it in blocks of
query rows under cv::parallel_for_ (cv::setNumThreads() applies); each row is searched
on its own, so the matches are the same for any number of threads.

match() is const and may be called from several threads at once once trained. The kd-tree,
BFMatcher and FlannBasedMatcher are searched concurrently (after train() they only read
their state); a matcher of any other class is called under a lock, one query at a time,
because DescriptorMatcher::knnMatch() is not const and such a class promises nothing.
addView(), addViewFeatures(), removeView(), removeLabel(), train(), clear(), read() and write()
may run beside match(), each as one step that a query sees before or after, never in between.
The other setters and the getters, viewKeypoints() and viewSizes() above all (references into
the views), are not synchronised with those changes.

Persistence (Algorithm::save(), read()): the views (removed ones marked), the ratio-test
parameters (the distinctiveness too; a format-2 model loads with it off), the keypoint cap,
the index engine and its parameters (a format-3 model loads with the default), a FAISS index
itself with its checksum (read() then needs no train(), and refuses an index that does not
match its checksum or its views; HoughRecognizer::save() puts it in a file of its own beside
the model, and the model names that file), a FAISS index trained apart (trainIndex()), the detector's
name and, when its Feature2D::write() stores any (AKAZE in OpenCV 4.6; SIFT, ORB and BRISK
store none), its parameters. read() keeps a detector that the caller
gave (create() or setFeature2D()) and throws when the model names another one; without one
it creates the model's (SIFT, ORB, AKAZE or BRISK, with the stored parameters, else the
defaults) and throws for another name. read() has the strong guarantee: on any error the
database is left as it was.
*/
class CV_EXPORTS_W ViewDatabase : public Algorithm
{
public:
    /** @param features detector and extractor for images (default SIFT::create()).
    @param matcher descriptor matcher (default: chosen at train() from the descriptor type).
    @param ratio ratio-test threshold (Lowe: 0.8).
    @param knn neighbours retrieved to find one of another label (2 to 300, else StsOutOfRange). */
    CV_WRAP static Ptr<ViewDatabase> create(const Ptr<Feature2D>& features = Ptr<Feature2D>(),
                                            const Ptr<DescriptorMatcher>& matcher = Ptr<DescriptorMatcher>(),
                                            double ratio = 0.8, int knn = 6);

    /** @brief Adds a view from an image (8-bit, 1 or 3 channels); returns its index.
    A view without keypoints is kept (it can never match). */
    CV_WRAP virtual int addView(InputArray image, const String& label) = 0;
    /** @brief Adds a view from precomputed features; returns its index.
    @param keypoints keypoints of the view.
    @param descriptors one row per keypoint.
    @param label the object the view shows.
    @param imageSize size of the view image (the Hough location bins scale with it). */
    CV_WRAP virtual int addViewFeatures(const std::vector<KeyPoint>& keypoints, InputArray descriptors,
                                        const String& label, Size imageSize) = 0;
    /** Builds the matcher index. Must be called after the last addView and before match(). With an
    index trained apart (trainIndex()) it adds the views that wait to that index instead, and
    trims its lists' spare capacity; it builds it again only once removed views hold more than 5%
    of its rows, or after a change of its settings, and builds that copy while queries go on. */
    CV_WRAP virtual void train() = 0;
    //! True once train() ran on the current views.
    CV_WRAP virtual bool isTrained() const = 0;
    //! Removes all views.
    CV_WRAP virtual void clear() CV_OVERRIDE = 0;

    /** @brief Detects keypoints and computes descriptors with the database's Feature2D.
    Throws on an empty image or an unsupported depth. */
    CV_WRAP virtual void detectAndCompute(InputArray image, CV_OUT std::vector<KeyPoint>& keypoints,
                                          OutputArray descriptors) const = 0;
    /** @brief Matches query descriptors against all views (see the class description).
    An empty descriptor set gives no matches; a type or width that differs from the
    training descriptors throws. */
    CV_WRAP virtual void match(InputArray queryDescriptors, CV_OUT std::vector<DMatch>& matches) const = 0;

    //! Number of views added.
    CV_WRAP virtual int getNumViews() const = 0;
    //! Label of a view (throws for an index out of range).
    CV_WRAP virtual String getLabel(int view) const = 0;
    //! Image size of a view (throws for an index out of range).
    CV_WRAP virtual Size getViewSize(int view) const = 0;
    //! Keypoints of a view, a copy (throws for an index out of range).
    CV_WRAP virtual std::vector<KeyPoint> getViewKeypoints(int view) const = 0;
    //! Descriptors of a view, one row per keypoint (throws for an index out of range).
    CV_WRAP virtual Mat getViewDescriptors(int view) const = 0;
    //! Keypoints of every view, indexed by view (no copy).
    virtual const std::vector<std::vector<KeyPoint> >& viewKeypoints() const = 0;
    //! Sizes of every view image, indexed by view.
    virtual const std::vector<Size>& viewSizes() const = 0;

    //! Threshold of the ratio test: nearest over nearest-other-label distance must be below it (default: create()).
    CV_WRAP virtual double getRatio() const = 0;
    //! Sets the ratio-test threshold, in (0, 1].
    CV_WRAP virtual void setRatio(double ratio) = 0;
    //! Neighbours fetched per query descriptor (to find one with another label; default: create()).
    CV_WRAP virtual int getKnn() const = 0;
    //! Sets the neighbours fetched per query descriptor (2 to 300, else StsOutOfRange).
    CV_WRAP virtual void setKnn(int knn) = 0;
    /** Matches kept per query keypoint, each to a different label (default 1: Lowe's ratio test
    against the nearest neighbour of another label). With n > 1 the nearest neighbour of each of
    the first n labels among the k nearest is kept while its distance is below ratio x the
    distance of the nearest neighbour of label n + 1 (with no label n + 1 among the k: of the
    neighbour after the last kept label's nearest; with none, kept), nearest first; match()
    fetches k = max(getKnn(), 3n) neighbours. A true match whose nearest neighbour belongs to a
    look-alike object, or to one of the many views of a large database, then still reaches the
    Hough vote, which decides among them; HoughRecognizer counts a false match as n times as
    likely in Lowe's probability model. doc/scale.md measures n = 8 among 10^3 and 10^4
    distractor views. Stored with the model (a model without it: 1). */
    CV_WRAP virtual int getLabelsPerKeypoint() const = 0;
    //! Sets the matches kept per query keypoint (1 to 100, else StsOutOfRange); see getLabelsPerKeypoint().
    CV_WRAP virtual void setLabelsPerKeypoint(int n) = 0;
    /** Cap on the keypoints of one image (training view or query), default 100000 (0: none;
    the largest image of the evaluation data, 2592 x 1944 px, gives 76008 SIFT keypoints, and
    a 50000 cap changed its results).
    Beyond it detectAndCompute() and addViewFeatures() keep the strongest by response (ties:
    the earlier keypoint) and log a warning; HoughRecognizer applies it to query features too.
    read() keeps the views of a model as they were saved.
    It bounds the memory of a query: matches, Hough votes and verification grow with it. */
    CV_WRAP virtual int getMaxKeypoints() const = 0;
    //! Sets the keypoint cap (>= 0; 0: none); see getMaxKeypoints().
    CV_WRAP virtual void setMaxKeypoints(int n) = 0;
    /** The training-side ratio (see the class description): a match to training keypoint t is
    kept only when its distance is below distinctiveness x (t's distance to the nearest
    descriptor of another label among its k neighbours); 0 (the default) turns the test off
    (doc/results.md measures it on the dev sets). Takes effect at the next train(), which
    computes those distances: one kNN search of every training descriptor, about the cost of
    matching a query with all of them. */
    CV_WRAP virtual double getDistinctiveness() const = 0;
    //! Sets the training-side ratio: 0 (off) or in (0, 1]; throws for another value. Train again after it.
    CV_WRAP virtual void setDistinctiveness(double ratio) = 0;
    //! The detector and extractor used on images (default SIFT::create()).
    CV_WRAP virtual Ptr<Feature2D> getFeature2D() const = 0;
    //! Replaces the detector and extractor (not null); views already added keep their features,
    //! and read() keeps this detector.
    CV_WRAP virtual void setFeature2D(const Ptr<Feature2D>& features) = 0;
    /** The matcher in use: after train(), a trained clone of the one given, or the default one for
    binary descriptors, and empty for float ones (the database's own kd-tree); before train(), the
    one given (see the class description). */
    CV_WRAP virtual Ptr<DescriptorMatcher> getMatcher() const = 0;
    //! Replaces the matcher; the database must be trained again.
    CV_WRAP virtual void setMatcher(const Ptr<DescriptorMatcher>& matcher) = 0;

    /** @brief Removes a view: its matches stop at once, without train().
    The view keeps its index (view indices stay stable), its label and size; its keypoints are
    dropped and getViewDescriptors() returns an empty matrix. Until the next train() the index still
    holds its descriptors and skips them, searching further where they were nearest, so the matches
    are those of a database without the view (for an exact index; an approximate one may differ a
    little), at some cost in time while many removed views remain; train() leaves them out (an index
    trained apart, see trainIndex(), keeps skipping them while they hold at most 5% of its rows).
    With distinctiveness on, the training-side distances still count the removed views until
    train(). Removal persists (save(), read()). Throws for an index out of range; removing a removed
    view does nothing. */
    CV_WRAP virtual void removeView(int view) = 0;
    //! Removes every view of a label (see removeView()); returns how many were removed (0: none had it).
    CV_WRAP virtual int removeLabel(const String& label) = 0;
    //! True when removeView() or removeLabel() removed the view (throws for an index out of range).
    CV_WRAP virtual bool isViewRemoved(int view) const = 0;

    /** The index engine, as a FAISS index_factory() string; empty (the default) for the
    database's own kd-tree over float descriptors (see the class description) and brute force
    over binary ones. Float descriptors take any FAISS factory string of an L2 index, e.g. "Flat"
    (exact), "HNSW32" (a graph over the raw vectors), "HNSW32,SQ8" (over 8-bit scalar-quantised
    ones, 1/4 of the memory), "IVF1024,SQ8"; binary descriptors take FAISS's binary indexes,
    "BFlat" (exact Hamming) or "BHNSW32" (FAISS has no NORM_HAMMING2: ORB with WTA_K 3 or 4 needs
    the default). A FAISS index holds the descriptors itself (the views' copies are released),
    grows in place when addView() follows train() (no rebuild; with distinctiveness on, the view
    waits for the train() that computes the training-side distances), and is stored with the model in
    FAISS's own format (inside it by write(), beside it by HoughRecognizer::save()), so read()
    rebuilds nothing. match() searches it as it does the kd-tree (blocks of query rows under
    cv::parallel_for_, one FAISS thread each). FAISS builds with its OpenMP threads
    (OMP_NUM_THREADS): HNSW graphs built with more than one thread differ from run to run (their
    searches on a given graph do not); an exact index gives the same neighbours for any count.
    Indexes that need training (IVF, PQ, SQ) are trained at train() on the views' descriptors,
    or once, apart from them, by trainIndex().
    An inverted file named without its list count ("IVF_HNSW32,PQ32", "IVF,SQ8", "BIVF") takes
    one from the database's size at each train(): the power of two nearest 4 sqrt(N) for N
    descriptors (the low end of FAISS's guide, 4-16 sqrt(N)), at most N / 39 (FAISS's minimum of
    training points per list), so that a list holds about sqrt(N) / 4 descriptors as the
    database grows; views added after train() join the lists it built. getBuiltIndex() gives
    the count taken. A string with a count keeps it. */
    CV_WRAP virtual String getIndex() const = 0;
    /** Sets the index engine (see getIndex()); train() builds it, and a factory string FAISS
    refuses throws there. A non-empty string throws StsNotImplemented in a build without FAISS
    (libfaiss-dev, CMake option RECOG3D_WITH_FAISS). The database must be trained again. */
    CV_WRAP virtual void setIndex(const String& description) = 0;
    /** The FAISS factory string of the index that train() or read() built: getIndex() with the
    list count it took where getIndex() names none (e.g. "IVF_HNSW32,PQ32" built over 4.5
    million descriptors as "IVF8192_HNSW32,PQ32"). Empty for the default engine, a matcher
    given by setMatcher(), or a database that is not trained (isTrained()). */
    CV_WRAP virtual String getBuiltIndex() const = 0;
    /** @brief Trains the FAISS index (setIndex()) on `descriptors` now, so that train() only adds
    the views to a copy of it.
    Training an inverted file's lists and a quantiser's codebooks on the views takes most of a
    large database's train() (doc/scale.md), and every train() repeats it. Trained once on a
    sample of generic descriptors (from photos that the queries are not among), the index is
    kept: each train() and each save() and read() keep it, views added after train() join its
    lists, and a database trained on no views holds an empty index that addView() grows in
    place. train() then adds the views that wait (added while the database was not trained) to
    the index as it is and gives back its lists' spare capacity, without decoding the views it
    holds. It builds the index again, adding the views that are not removed one at a time (decoded
    from the index that holds them), only once removed views hold more than 5% of its rows, or
    after setIndexParameters(). An inverted file named without its list count takes it from the
    sample's rows (see getIndex()); name the count for a database much larger than the sample.
    @param descriptors one row per descriptor, CV_32F or CV_8U of the views' width; an empty
    matrix drops the training, and train() trains on the views again.
    Throws StsBadArg without a FAISS index (setIndex()), for NaN or Inf, another type or width
    than the views', or a sample FAISS cannot train on (FAISS wants 39 rows per list). The
    database must be trained again; setIndex() with another string drops the training. */
    CV_WRAP virtual void trainIndex(InputArray descriptors) = 0;
    //! True while the FAISS index is trained apart from the views (trainIndex()).
    CV_WRAP virtual bool isIndexTrainedApart() const = 0;
    /** True while the FAISS index's lists are memory-mapped from the model's data file
    (HoughRecognizer::load() with mapIndex), until a view added copies them into memory. */
    CV_WRAP virtual bool isIndexMapped() const = 0;
    /** Search parameters of a FAISS index, in FAISS's ParameterSpace syntax: comma-separated
    name=value pairs, e.g. "efSearch=64" (HNSW) or "nprobe=16" (IVF); empty: FAISS's defaults.
    Binary indexes take efSearch and nprobe. Stored with the model. */
    CV_WRAP virtual String getIndexParameters() const = 0;
    //! Sets the FAISS search parameters (see getIndexParameters()); applied at the next train() or read().
    CV_WRAP virtual void setIndexParameters(const String& parameters) = 0;

    //! The node name of this algorithm in files written by Algorithm::save().
    String getDefaultName() const CV_OVERRIDE { return "Recog3D_ViewDatabase"; }
};

//! @}

} // namespace cv

#endif
