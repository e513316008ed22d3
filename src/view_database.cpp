// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Training views and kNN matching with Lowe's ratio test against the nearest
// neighbour of another label. Views without descriptors are kept (so view
// indices stay stable) but never enter the matcher; `matcherView_` maps the
// matcher's image index back to the view.
//
// Float descriptors (the default matcher) are searched by a FLANN kd-tree that the
// database builds on its own storage: at train() the views' descriptors move into one
// matrix, each view keeps a row range of it, and the index points into it. A
// FlannBasedMatcher would hold two more copies (its merged matrix, and
// cv::flann::Index's copy of that): 3.6x the raw descriptors per view instead of 1.6x.
#include "precomp.hpp"
#include "geometry.hpp"
#include "persistence.hpp"

#include <opencv2/core/utils/logger.hpp>
#include <opencv2/flann.hpp>

#include <map>
#include <memory>
#include <mutex>
#include <typeinfo>

namespace cv {
namespace {

using namespace recog3d;

// 2: the detector's parameters, when Feature2D::write() stores any (featureParameters).
// 3: distinctiveness, the training-side ratio test.
const int kDatabaseFormatVersion = 3;

Ptr<Feature2D> featuresByName(const String& name)
{
    if (name == "Feature2D.SIFT")
        return SIFT::create();
    if (name == "Feature2D.ORB")
        return ORB::create();
    if (name == "Feature2D.AKAZE")
        return AKAZE::create();
    if (name == "Feature2D.BRISK")
        return BRISK::create();
    return Ptr<Feature2D>();
}

class ViewDatabaseImpl CV_FINAL : public ViewDatabase
{
public:
    ViewDatabaseImpl(const Ptr<Feature2D>& features, const Ptr<DescriptorMatcher>& matcher, double ratio, int knn)
        : features_(features ? features : Ptr<Feature2D>(SIFT::create())), featuresGiven_(!features.empty()),
          userMatcher_(matcher), trained_(false)
    {
        setRatio(ratio);
        setKnn(knn);
    }

    int addView(InputArray image, const String& label) CV_OVERRIDE
    {
        std::vector<KeyPoint> kps;
        Mat desc;
        detectAndCompute(image, kps, desc);
        return addViewFeatures(kps, desc, label, image.size());
    }

    int addViewFeatures(const std::vector<KeyPoint>& keypointsIn, InputArray descriptors, const String& label,
                        Size imageSize) CV_OVERRIDE
    {
        Mat desc = descriptors.getMat();
        CV_CheckEQ((int)keypointsIn.size(), desc.empty() ? 0 : desc.rows,
                   "addViewFeatures: one descriptor row per keypoint is required");
        std::vector<KeyPoint> keypoints = keypointsIn;
        capFeatures(keypoints, desc, "addViewFeatures");
        CV_CheckGT(imageSize.width, 0, "addViewFeatures: imageSize must be positive");
        CV_CheckGT(imageSize.height, 0, "addViewFeatures: imageSize must be positive");
        if (!desc.empty())
        {
            CV_CheckEQ(desc.channels(), 1, "addViewFeatures: descriptors must be single-channel");
            CV_Check(desc.type(), desc.type() == CV_32F || desc.type() == CV_8U,
                     "addViewFeatures: descriptors must be CV_32F or CV_8U");
            if (desc.type() == CV_32F && !checkRange(desc))
                CV_Error(Error::StsBadArg, "addViewFeatures: descriptors contain NaN or Inf");
            for (const Mat& d : descriptors_)
                if (!d.empty() && (d.type() != desc.type() || d.cols != desc.cols))
                    CV_Error(Error::StsBadArg, "addViewFeatures: descriptor type/width differs from earlier views");
        }
        for (const KeyPoint& k : keypoints)
            if (!std::isfinite(k.pt.x) || !std::isfinite(k.pt.y) || !std::isfinite(k.size) || !std::isfinite(k.angle))
                CV_Error(Error::StsBadArg, "addViewFeatures: keypoints contain NaN or Inf");
        keypoints_.push_back(keypoints);
        descriptors_.push_back(desc.clone());
        labels_.push_back(label);
        sizes_.push_back(imageSize);
        trained_ = false;
        return (int)labels_.size() - 1;
    }

    void train() CV_OVERRIDE
    {
        std::map<String, int> ids;
        labelIds_.assign(labels_.size(), 0);
        for (size_t v = 0; v < labels_.size(); v++)
        {
            std::map<String, int>::iterator it = ids.find(labels_[v]);
            if (it == ids.end())
                it = ids.insert(std::make_pair(labels_[v], (int)ids.size())).first;
            labelIds_[v] = it->second;
        }
        std::vector<Mat> used;
        matcherView_.clear();
        descType_ = -1;
        descCols_ = 0;
        for (size_t v = 0; v < descriptors_.size(); v++)
        {
            if (descriptors_[v].empty())
                continue;
            used.push_back(descriptors_[v]);
            matcherView_.push_back((int)v);
            descType_ = descriptors_[v].type();
            descCols_ = descriptors_[v].cols;
        }
        activeMatcher_.release();
        lockMatcher_ = false;
        kdTree_.reset();
        merged_.release();
        viewStart_.clear();
        otherLabelDistance_.clear();
        if (used.empty())
        {
            trained_ = true;
            return;
        }
        // FLANN's randomised kd-trees draw from cv::theRNG(): a fixed seed makes training
        // repeatable; the caller's generator state is restored afterwards.
        const RNG saved = theRNG();
        theRNG() = RNG(0x5eed);
        try
        {
            if (userMatcher_ || descType_ == CV_8U)
            {
                activeMatcher_ = userMatcher_ ? userMatcher_->clone(true)
                                              : Ptr<DescriptorMatcher>(BFMatcher::create(binaryNorm()));
                activeMatcher_->add(used);
                activeMatcher_->train();
                // OpenCV's two matchers only read their state in knnMatch() once trained; any
                // other class is called under a lock (see the class description).
                const DescriptorMatcher& trained = *activeMatcher_;
                const std::type_info& type = typeid(trained);
                lockMatcher_ = type != typeid(BFMatcher) && type != typeid(FlannBasedMatcher);
            }
            else
                buildKdTree(used);
        }
        catch (...)
        {
            theRNG() = saved;
            throw;
        }
        theRNG() = saved;
        findOtherLabelDistances((int)ids.size());
        trained_ = true;
    }

    bool isTrained() const CV_OVERRIDE { return trained_; }

    void clear() CV_OVERRIDE
    {
        keypoints_.clear();
        descriptors_.clear();
        labels_.clear();
        sizes_.clear();
        labelIds_.clear();
        matcherView_.clear();
        activeMatcher_.release();
        kdTree_.reset();
        merged_.release();
        viewStart_.clear();
        otherLabelDistance_.clear();
        trained_ = false;
    }

    bool empty() const CV_OVERRIDE { return labels_.empty(); }

    void detectAndCompute(InputArray image, std::vector<KeyPoint>& keypoints, OutputArray descriptors) const CV_OVERRIDE
    {
        CV_Assert(features_);
        Mat img = image.getMat();
        if (img.empty())
            CV_Error(Error::StsBadArg, "detectAndCompute: the image is empty");
        if (img.depth() != CV_8U)
            CV_Error_(Error::StsBadArg, ("detectAndCompute: the image must be 8-bit (CV_8U), got %s; convert it first, "
                                         "e.g. img.convertTo(img8, CV_8U, 1/256.) for 16-bit data",
                                         typeToString(img.type()).c_str()));
        Mat gray;
        if (img.channels() == 1)
            gray = img;
        else if (img.channels() == 3)
            cvtColor(img, gray, COLOR_BGR2GRAY);
        else if (img.channels() == 4)
            cvtColor(img, gray, COLOR_BGRA2GRAY);
        else
            CV_Error_(Error::StsBadArg, ("detectAndCompute: 1, 3 or 4 channels expected (got %d)", img.channels()));
        features_->detectAndCompute(gray, noArray(), keypoints, descriptors);
        if (maxKeypoints_ > 0 && (int)keypoints.size() > maxKeypoints_)
        {
            Mat desc = descriptors.getMat();
            capFeatures(keypoints, desc, "detectAndCompute");
            desc.copyTo(descriptors);
        }
    }

    int getMaxKeypoints() const CV_OVERRIDE { return maxKeypoints_; }
    void setMaxKeypoints(int n) CV_OVERRIDE
    {
        maxKeypoints_ = checkedValue(n, n >= 0, "maxKeypoints must be >= 0 (0: no cap)");
    }

    void match(InputArray queryDescriptors, std::vector<DMatch>& matches) const CV_OVERRIDE
    {
        matches.clear();
        if (!trained_)
            CV_Error(Error::StsError, "ViewDatabase::match: call train() first");
        Mat q = queryDescriptors.getMat();
        if (q.empty() || (!activeMatcher_ && !kdTree_))
            return;
        if (q.type() != descType_ || q.cols != descCols_)
            CV_Error_(Error::StsBadArg, ("ViewDatabase::match: query descriptors are type %d x %d columns, the views "
                                         "were trained with type %d x %d",
                                         q.type(), q.cols, descType_, descCols_));
        if (q.type() == CV_32F && !checkRange(q))
            CV_Error(Error::StsBadArg, "ViewDatabase::match: query descriptors contain NaN or Inf");
        std::vector<std::vector<DMatch> > knn;
        searchKnn(q, knn);
        matches.reserve(knn.size());
        for (const std::vector<DMatch>& nn : knn)
        {
            if (nn.empty())
                continue;
            DMatch best = nn[0];
            best.imgIdx = matcherView_[best.imgIdx];
            const int label = labelIds_[best.imgIdx];
            const DMatch* reference = 0;
            for (size_t j = 1; j < nn.size() && !reference; j++)
                if (labelIds_[matcherView_[nn[j].imgIdx]] != label)
                    reference = &nn[j];
            if (!reference && nn.size() > 1)
                reference = &nn[1];
            if (reference && !(best.distance < ratio_ * reference->distance))
                continue;
            if (!otherLabelDistance_.empty() &&
                !(best.distance < distinctiveness_ * otherLabelDistance_[best.imgIdx][best.trainIdx]))
                continue;
            matches.push_back(best);
        }
    }

    int getNumViews() const CV_OVERRIDE { return (int)labels_.size(); }
    String getLabel(int view) const CV_OVERRIDE { return labels_[checkView(view)]; }
    Size getViewSize(int view) const CV_OVERRIDE { return sizes_[checkView(view)]; }
    std::vector<KeyPoint> getViewKeypoints(int view) const CV_OVERRIDE { return keypoints_[checkView(view)]; }
    Mat getViewDescriptors(int view) const CV_OVERRIDE { return descriptors_[checkView(view)]; }
    const std::vector<std::vector<KeyPoint> >& viewKeypoints() const CV_OVERRIDE { return keypoints_; }
    const std::vector<Size>& viewSizes() const CV_OVERRIDE { return sizes_; }

    double getRatio() const CV_OVERRIDE { return ratio_; }
    void setRatio(double ratio) CV_OVERRIDE
    {
        ratio_ = checkedValue(ratio, ratio > 0 && ratio <= 1, "ratio must be in (0, 1]");
    }
    double getDistinctiveness() const CV_OVERRIDE { return distinctiveness_; }
    void setDistinctiveness(double ratio) CV_OVERRIDE
    {
        CV_Check(ratio, ratio == 0 || (ratio > 0 && ratio <= 1), "distinctiveness must be 0 (off) or in (0, 1]");
        distinctiveness_ = ratio;
        trained_ = false;
    }
    int getKnn() const CV_OVERRIDE { return knn_; }
    void setKnn(int knn) CV_OVERRIDE
    {
        CV_CheckGE(knn, 2, "knn must be at least 2");
        knn_ = knn;
    }
    Ptr<Feature2D> getFeature2D() const CV_OVERRIDE { return features_; }
    void setFeature2D(const Ptr<Feature2D>& features) CV_OVERRIDE
    {
        CV_Assert(features);
        features_ = features;
        featuresGiven_ = true;
    }
    Ptr<DescriptorMatcher> getMatcher() const CV_OVERRIDE { return activeMatcher_ ? activeMatcher_ : userMatcher_; }
    void setMatcher(const Ptr<DescriptorMatcher>& matcher) CV_OVERRIDE
    {
        userMatcher_ = matcher;
        trained_ = false;
    }

    void write(FileStorage& fs) const CV_OVERRIDE
    {
        writeFormatHeader(fs, getDefaultName(), kDatabaseFormatVersion);
        fs << "ratio" << ratio_ << "knn" << knn_ << "maxKeypoints" << maxKeypoints_ << "distinctiveness"
           << distinctiveness_;
        fs << "features" << String(features_->getDefaultName());
        fs << "featureParameters" << "{";
        features_->write(fs);
        fs << "}";
        fs << "views" << "[";
        for (size_t v = 0; v < labels_.size(); v++)
        {
            fs << "{" << "label" << labels_[v] << "size" << sizes_[v] << "count" << (int)keypoints_[v].size();
            fs << "keypoints" << keypoints_[v] << "descriptors" << descriptors_[v] << "}";
        }
        fs << "]";
    }

    /** Validates everything into a new database first and takes its contents only then, so a
    throw leaves this one as it was. The detector is the caller's when one was given (create(),
    setFeature2D()), and a model of another detector is refused; else it is the model's. */
    void read(const FileNode& fn) CV_OVERRIDE
    {
        checkFormatHeader(fn, getDefaultName(), kDatabaseFormatVersion);
        ViewDatabaseImpl next(readFeatures(fn), userMatcher_, ratio_, knn_);
        next.featuresGiven_ = featuresGiven_;
        next.setDistinctiveness(readOr(fn, "distinctiveness", 0.));  // format 2 and older: off
        next.setRatio(readOr(fn, "ratio", ratio_));
        next.setKnn(readOr(fn, "knn", knn_));
        next.setMaxKeypoints(readOr(fn, "maxKeypoints", maxKeypoints_));
        FileNode views = fn["views"];
        if (!views.empty() && !views.isSeq())
            CV_Error(Error::StsParseError, "ViewDatabase::read: 'views' must be a sequence");
        for (FileNodeIterator it = views.begin(); it != views.end(); ++it)
        {
            const FileNode& vn = *it;
            if (!vn.isMap())
                CV_Error(Error::StsParseError, "ViewDatabase::read: each view must be a map");
            String label;
            Size size;
            int count = -1;
            std::vector<KeyPoint> kps;
            Mat desc;
            readRequired(vn, "label", label);
            readRequired(vn, "size", size);
            readRequired(vn, "count", count);
            readRequired(vn, "keypoints", kps);
            readRequired(vn, "descriptors", desc);
            if (count != (int)kps.size() || (!desc.empty() && desc.rows != count))
                CV_Error_(Error::StsParseError, ("ViewDatabase::read: view %d claims %d keypoints, holds %d keypoints "
                                                 "and %d descriptors",
                                                 next.getNumViews(), count, (int)kps.size(), desc.rows));
            next.addViewFeatures(kps, desc, label, size);
        }
        *this = std::move(next);
    }

private:
    /** The detector for a model's node: the caller's (when given), which must carry the stored
    name; else one of the stored name, with the stored parameters when there are any. */
    Ptr<Feature2D> readFeatures(const FileNode& fn) const
    {
        String stored;
        readOptional(fn, "features", stored);
        if (stored.empty())
            return features_;
        if (featuresGiven_)
        {
            if (stored != features_->getDefaultName())
                CV_Error_(Error::StsBadArg, ("ViewDatabase::read: the model was trained with %s, the given detector is "
                                             "%s; pass the model's detector, or none to get a default one",
                                             stored.c_str(), features_->getDefaultName().c_str()));
            return features_;
        }
        Ptr<Feature2D> f = featuresByName(stored);
        if (!f)
            CV_Error_(Error::StsBadArg, ("ViewDatabase::read: the model was trained with %s, which this module cannot "
                                         "create; pass that detector (create() or load())",
                                         stored.c_str()));
        const FileNode params = fn["featureParameters"];
        if (params.isMap() && params.size() > 0)
            f->read(params);
        return f;
    }

    //! Norm of the default binary matcher: the detector's own when it computes these descriptors.
    int binaryNorm() const
    {
        if (features_->descriptorType() == CV_8U && features_->descriptorSize() == descCols_)
        {
            const int norm = features_->defaultNorm();
            if (norm == NORM_HAMMING || norm == NORM_HAMMING2)
                return norm;
        }
        return NORM_HAMMING;
    }

    //! Keeps the maxKeypoints_ strongest keypoints and their descriptor rows (a warning says so).
    void capFeatures(std::vector<KeyPoint>& keypoints, Mat& desc, const char* where) const
    {
        if (maxKeypoints_ <= 0 || (int)keypoints.size() <= maxKeypoints_)
            return;
        const std::vector<int> keep = strongestKeypoints(keypoints, maxKeypoints_);
        CV_LOG_WARNING(NULL, "recog3d: " << where << ": " << keypoints.size() << " keypoints, keeping the "
                                         << keep.size() << " strongest (ViewDatabase::setMaxKeypoints)");
        std::vector<KeyPoint> k(keep.size());
        for (size_t i = 0; i < keep.size(); i++)
            k[i] = keypoints[keep[i]];
        keypoints.swap(k);
        desc = selectRows(desc, keep);
    }

    //! The k (knn_, at most the database's size) nearest training descriptors of each row of q.
    void searchKnn(const Mat& q, std::vector<std::vector<DMatch> >& knn) const
    {
        // FLANN refuses k above the index size (a database of one or two keypoints).
        int total = 0;
        for (int v : matcherView_)
            total += descriptors_[v].rows;
        const int k = std::min(knn_, total);
        if (kdTree_)
            kdTreeKnn(q, k, knn);
        else if (lockMatcher_)
        {
            std::lock_guard<std::mutex> lock(*matcherMutex_);
            activeMatcher_->knnMatch(q, knn, k);
        }
        else
            activeMatcher_->knnMatch(q, knn, k);
    }

    /** With distinctiveness on: each training keypoint's distance to the nearest descriptor of
    another label among its k neighbours (+inf when there is none), by view. Off, or with one
    of the `labels`, there is nothing to compare and nothing is stored. */
    void findOtherLabelDistances(int labels)
    {
        otherLabelDistance_.clear();
        if (distinctiveness_ <= 0 || matcherView_.empty() || labels < 2)
            return;
        std::vector<std::vector<float> > distance(labels_.size());
        for (int v : matcherView_)
        {
            distance[v].assign(descriptors_[v].rows, std::numeric_limits<float>::infinity());
            std::vector<std::vector<DMatch> > knn;
            searchKnn(descriptors_[v], knn);
            for (size_t i = 0; i < knn.size(); i++)
                for (const DMatch& n : knn[i])
                    if (labelIds_[matcherView_[n.imgIdx]] != labelIds_[v])
                    {
                        distance[v][i] = n.distance;
                        break;
                    }
        }
        otherLabelDistance_.swap(distance);
    }

    typedef cvflann::L2<float> KdDistance;
    typedef cvflann::Index<KdDistance> KdTree;

    /** Moves the descriptors of the matcher's views into one matrix (each view keeps a
    row range of it) and builds 4 randomised kd-trees on it, as FlannBasedMatcher with
    KDTreeIndexParams(4) would, without its copies. cvflann's index API, not cv::flann::Index
    (which copies its data): the database holds 1.57x the raw descriptors, against 3.6x
    through FlannBasedMatcher (doc/perf.md, Recognize), with the same matches
    (Recog3D_ViewDatabase.default_kd_tree_matches_flann_based_matcher). */
    void buildKdTree(const std::vector<Mat>& used)
    {
        int rows = 0;
        for (const Mat& d : used)
            rows += d.rows;
        merged_.create(rows, descCols_, CV_32F);
        viewStart_.resize(used.size() + 1);
        int at = 0;
        for (size_t k = 0; k < used.size(); k++)
        {
            viewStart_[k] = at;
            used[k].copyTo(merged_.rowRange(at, at + used[k].rows));
            descriptors_[matcherView_[k]] = merged_.rowRange(at, at + used[k].rows);
            at += used[k].rows;
        }
        viewStart_[used.size()] = at;
        const cvflann::Matrix<float> data(merged_.ptr<float>(), (size_t)merged_.rows, (size_t)merged_.cols);
        kdTree_.reset(new KdTree(data, cvflann::KDTreeIndexParams(4)));
        kdTree_->buildIndex();
    }

    /** k nearest neighbours of each query row in the kd-tree (64 checks), converted as
    FlannBasedMatcher does: imgIdx the matcher's view, distance the L2 norm. The rows are
    searched in blocks under cv::parallel_for_ (cvflann searches one row at a time, with
    its own result set: the same neighbours for any thread count). */
    void kdTreeKnn(const Mat& queryIn, int k, std::vector<std::vector<DMatch> >& knn) const
    {
        const Mat query = queryIn.isContinuous() ? queryIn : queryIn.clone();
        knn.assign(query.rows, std::vector<DMatch>());
        const int blockRows = 32;
        const int blocks = (query.rows + blockRows - 1) / blockRows;
        parallel_for_(Range(0, blocks), [&](const Range& range) {
            const int begin = range.start * blockRows, end = std::min(query.rows, range.end * blockRows);
            Mat indices(end - begin, k, CV_32S), dists(end - begin, k, CV_32F);
            const cvflann::Matrix<float> q((float*)query.ptr<float>(begin), (size_t)(end - begin), (size_t)query.cols);
            cvflann::Matrix<int> idx(indices.ptr<int>(), (size_t)indices.rows, (size_t)k);
            cvflann::Matrix<float> dst(dists.ptr<float>(), (size_t)dists.rows, (size_t)k);
            kdTree_->knnSearch(q, idx, dst, k, cvflann::SearchParams(64));
            for (int i = begin; i < end; i++)
            {
                knn[i].reserve(k);
                for (int j = 0; j < k; j++)
                {
                    const int global = indices.at<int>(i - begin, j);
                    if (global < 0)
                        continue;
                    const int view = (int)(std::upper_bound(viewStart_.begin(), viewStart_.end(), global) -
                                           viewStart_.begin()) - 1;
                    const float distance = std::sqrt(dists.at<float>(i - begin, j));
                    knn[i].push_back(DMatch(i, global - viewStart_[view], view, distance));
                }
            }
        });
    }

    int checkView(int view) const
    {
        CV_CheckGE(view, 0, "view index out of range");
        CV_CheckLT(view, (int)labels_.size(), "view index out of range");
        return view;
    }

    Ptr<Feature2D> features_;
    bool featuresGiven_;              // by the caller: read() keeps it
    Ptr<DescriptorMatcher> userMatcher_;
    Ptr<DescriptorMatcher> activeMatcher_;
    bool lockMatcher_ = false;        // activeMatcher_ is neither BFMatcher nor FlannBasedMatcher
    std::shared_ptr<std::mutex> matcherMutex_ = std::make_shared<std::mutex>();
    std::unique_ptr<KdTree> kdTree_;  // float descriptors and no matcher given
    Mat merged_;                      // the kd-tree's data; descriptors_ of its views are row ranges of it
    std::vector<int> viewStart_;      // first row in merged_ of each matcher view, and the total
    double ratio_;
    int knn_;
    double distinctiveness_ = 0.;     // the training-side ratio, 0: off
    // With distinctiveness on, by view: each keypoint's distance to the nearest other label.
    std::vector<std::vector<float> > otherLabelDistance_;
    std::vector<std::vector<KeyPoint> > keypoints_;
    std::vector<Mat> descriptors_;
    std::vector<String> labels_;
    std::vector<Size> sizes_;
    std::vector<int> labelIds_;
    std::vector<int> matcherView_;
    int descType_ = -1;
    int descCols_ = 0;
    int maxKeypoints_ = 100000;
    bool trained_;
};

} // namespace

Ptr<ViewDatabase> ViewDatabase::create(const Ptr<Feature2D>& features, const Ptr<DescriptorMatcher>& matcher,
                                       double ratio, int knn)
{
    return makePtr<ViewDatabaseImpl>(features, matcher, ratio, knn);
}

} // namespace cv
