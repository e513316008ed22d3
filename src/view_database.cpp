// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Training views and kNN matching with Lowe's ratio test against the nearest
// neighbour of another label. Views without descriptors are kept (so view
// indices stay stable) but never enter the matcher; `matcherView_` maps the
// matcher's image index back to the view.
//
// Without a matcher, an index engine (descriptor_index.hpp) searches the views. The
// default for float descriptors is a FLANN kd-tree that the database builds on its own
// storage: at train() the views' descriptors move into one matrix, each view keeps a row
// range of it, and the index points into it. A FlannBasedMatcher would hold two more
// copies (its merged matrix, and cv::flann::Index's copy of that): 3.6x the raw
// descriptors per view instead of 1.6x. A FAISS engine (setIndex()) holds the
// descriptors itself, so the views keep none; it grows in place, and save() stores it.
// Removed views stay in the index until train() and are skipped by searchKnn().
#include "precomp.hpp"
#include "geometry.hpp"
#include "persistence.hpp"
#include "descriptor_index.hpp"

#include <opencv2/core/utils/filesystem.hpp>
#include <opencv2/core/utils/logger.hpp>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <typeinfo>

namespace cv {
namespace {

using namespace recog3d;

// 2: the detector's parameters, when Feature2D::write() stores any (featureParameters).
// 3: distinctiveness, the training-side ratio test.
// 4: the index engine, its FAISS index (indexData) and removed views.
// 5: the FAISS index may be in a file beside the model (indexData.file).
// 6: save() puts the views' keypoints and descriptors, and a FAISS index or the kd-tree's trees, in a data
// file beside the model (data).
// 7: a FAISS index trained apart from the views (indexTraining).
const int kDatabaseFormatVersion = 7;
// Beyond this many labels per query keypoint (k = 3 x as many neighbours) the ratio test no longer tests.
const int kMaxLabelsPerKeypoint = 100;
// The most neighbours one query descriptor fetches, knn or 3 x labels per keypoint: each query row
// holds k of them, so an unbounded k (a corrupt model's) would fetch every training descriptor.
const int kMaxKnn = 3 * kMaxLabelsPerKeypoint;
// train() of an index trained apart keeps removed views' rows (skipped by every search) while they
// are at most this share of its rows, rather than add every other view again. Where they are nearest
// a query row is searched again: with 5% of 500,000 random rows removed, matching took 16% longer.
const double kMaxRemovedShare = 0.05;
// The widest descriptor a data file may claim, in elements (SIFT's are 128 wide).
const int kMaxDescriptorCols = 1 << 16;

// The first bytes of a model's data file (format 6), and of a format 5 model's index file.
const char kDataFileMagic[] = "recog3d model data 1\n";
const char kIndexFileMagic[] = "recog3d FAISS index 1\n";
// The data file holds keypoints as their bytes.
static_assert(std::is_trivially_copyable<KeyPoint>::value && sizeof(KeyPoint) == 28, "KeyPoint is 7 plain fields");

const uint64_t kFnvOffset = 1469598103934665603ull, kFnvPrime = 1099511628211ull;

//! FNV-1a over the bytes: a FAISS index stored inside a model (or in a format 5 index file) that
//! was damaged, or swapped for another, is refused.
String checksum(const std::vector<uchar>& bytes)
{
    uint64_t h = kFnvOffset;
    for (uchar b : bytes)
        h = (h ^ b) * kFnvPrime;
    return format("%016llx", (unsigned long long)h);
}

/** The data file's checksum: FNV-1a over 8-byte words (in the machine's byte order), whatever
the pieces the bytes come in (a last partial word is padded with zeros and its length mixed
in); a data file holds gigabytes, and this is 8x faster than checksum() (doc/notes.md). */
class Checksum
{
public:
    void add(const void* data, size_t n)
    {
        const uchar* p = (const uchar*)data;
        for (; n > 0 && filled_ > 0; n--)
            push(*p++);
        for (; n >= 8; n -= 8, p += 8)
        {
            uint64_t w;
            std::memcpy(&w, p, 8);
            h_ = (h_ ^ w) * kFnvPrime;
        }
        for (; n > 0; n--)
            push(*p++);
    }
    String hex() const
    {
        const uint64_t h = filled_ ? (h_ ^ word_ ^ ((uint64_t)filled_ << 56)) * kFnvPrime : h_;
        return format("%016llx", (unsigned long long)h);
    }

private:
    void push(uchar b)
    {
        word_ |= (uint64_t)b << (8 * filled_);
        if (++filled_ < 8)
            return;
        h_ = (h_ ^ word_) * kFnvPrime;
        word_ = 0;
        filled_ = 0;
    }

    uint64_t h_ = kFnvOffset, word_ = 0;
    int filled_ = 0;
};

/** Opens a file that starts with `magic` (a recog3d data or index file), positioned after it;
`size` is what follows the magic. A missing file or another magic throws. */
std::ifstream openDataFile(const String& path, const char* magic, size_t& size)
{
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    if (!in)
        CV_Error_(Error::StsParseError, ("ViewDatabase::read: cannot open the model's data file %s", path.c_str()));
    const size_t length = std::strlen(magic), total = (size_t)in.tellg();
    std::vector<char> header(length);
    in.seekg(0);
    if (total < length || !in.read(header.data(), length) || std::memcmp(header.data(), magic, length) != 0)
        CV_Error_(Error::StsParseError, ("ViewDatabase::read: %s is not a recog3d data file of this model",
                                         path.c_str()));
    size = total - length;
    return in;
}

/** A model's data file as save() writes it, bytes appended in order. Destroyed before finish(),
after a throw, it removes the file. */
class DataWriter
{
public:
    explicit DataWriter(const String& path) : path_(path), f_(std::fopen(path.c_str(), "wb"))
    {
        if (!f_)
            CV_Error_(Error::StsError, ("ViewDatabase: cannot write the data file %s: %s", path.c_str(),
                                        std::strerror(errno)));
        ok_ = std::fputs(kDataFileMagic, f_) >= 0;
    }
    ~DataWriter()
    {
        if (!f_)
            return;
        std::fclose(f_);
        std::remove(path_.c_str());
    }
    void write(const void* data, size_t n)
    {
        ok_ = ok_ && (n == 0 || std::fwrite(data, 1, n, f_) == n);
        sum_.add(data, n);
    }
    //! Adds a count that the model states to the checksum, so that the model must state it again.
    void bind(int value) { sum_.add(&value, sizeof(value)); }
    //! The checksum of what was written so far.
    String sum() const { return sum_.hex(); }
    //! Closes the file and returns its checksum; a failed or short write throws.
    String finish()
    {
        const int error = errno;
        const bool closed = std::fclose(f_) == 0;
        f_ = nullptr;
        if (!closed || !ok_)
        {
            std::remove(path_.c_str());
            CV_Error_(Error::StsError, ("ViewDatabase: writing the data file %s failed: %s", path_.c_str(),
                                        std::strerror(ok_ ? errno : error)));
        }
        return sum_.hex();
    }

private:
    String path_;
    FILE* f_;
    bool ok_;
    Checksum sum_;
};

//! A model's data file read in the order DataWriter wrote it, never past its end.
class DataReader
{
public:
    explicit DataReader(const String& path)
        : path_(path), in_(openDataFile(path, kDataFileMagic, left_)), end_(std::strlen(kDataFileMagic) + left_)
    {
    }
    //! Where the next byte is, from the start of the file.
    size_t offset() const { return end_ - left_; }
    //! Throws unless `n` more bytes are there.
    void check(size_t n) const
    {
        if (n > left_)
            CV_Error_(Error::StsParseError, ("ViewDatabase::read: the data file %s ends before the model's views "
                                             "and index do", path_.c_str()));
    }
    void read(void* data, size_t n)
    {
        check(n);
        if (!in_.read((char*)data, n))
            CV_Error_(Error::StsParseError, ("ViewDatabase::read: cannot read the data file %s", path_.c_str()));
        left_ -= n;
        sum_.add(data, n);
    }
    void bind(int value) { sum_.add(&value, sizeof(value)); }  // as DataWriter::bind()
    std::vector<uchar> rest()
    {
        std::vector<uchar> bytes(left_);
        read(bytes.data(), bytes.size());
        return bytes;
    }
    /** Throws unless everything was read and its checksum is `expected`; with `rest` true,
    unless what was read so far has that checksum. */
    void verify(const String& expected, bool rest = false) const
    {
        if ((left_ != 0 && !rest) || sum_.hex() != expected)
            CV_Error_(Error::StsParseError, ("ViewDatabase::read: the data file %s does not match its model's "
                                             "checksum (a damaged or foreign file)", path_.c_str()));
    }

private:
    String path_;
    size_t left_ = 0;
    std::ifstream in_;
    size_t end_;
    Checksum sum_;
};

/** Writes `bytes` into the node being written: appended to the data file when there is one (the
node states their size, which the data file's checksum binds), else inline with their checksum. */
void writeBytes(FileStorage& fs, const std::vector<uchar>& bytes, DataWriter* data)
{
    if (data)
    {
        CV_Assert(bytes.size() <= (size_t)INT_MAX);
        fs << "size" << (int)bytes.size();
        data->bind((int)bytes.size());
        data->write(bytes.data(), bytes.size());
        return;
    }
    fs << "checksum" << checksum(bytes) << "bytes" << "[:";
    fs.writeRaw("u", bytes.data(), bytes.size());
    fs << "]";
}

//! The bytes that writeBytes() wrote into `node`; throws for a malformed node or bytes that fail their checksum.
std::vector<uchar> readBytes(const FileNode& node, DataReader* data)
{
    std::vector<uchar> bytes;
    if (data)
    {
        int size = -1;
        readRequired(node, "size", size);
        CV_Check(size, size >= 0, "ViewDatabase::read: a negative size of stored bytes");
        data->check((size_t)size);
        data->bind(size);
        bytes.resize((size_t)size);
        data->read(bytes.data(), bytes.size());
        return bytes;
    }
    String sum;
    readRequired(node, "checksum", sum);
    const FileNode raw = node["bytes"];
    if (!raw.isSeq())
        CV_Error(Error::StsParseError, "ViewDatabase::read: stored bytes are missing");
    bytes.resize(raw.size());
    raw.readRaw("u", bytes.data(), bytes.size());
    if (checksum(bytes) != sum)
        CV_Error(Error::StsParseError, "ViewDatabase::read: stored bytes do not match their checksum (a damaged or "
                                       "foreign model)");
    return bytes;
}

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
        checkViewFeatures(keypoints, desc, imageSize);
        desc = desc.clone();
        std::unique_lock<ViewsMutex> lock = lockToChange();
        const int view = appendView(keypoints, desc, label, imageSize);
        if (desc.empty() || !trained_)
            return view;
        // Grows a trained index in place; an engine that cannot grow, a matcher, or the
        // training-side distances (which every new view changes) wait for the next train().
        if (!index_ || !index_->canAdd() || distinctiveness_ > 0)
        {
            trained_ = false;
            return view;
        }
        addToIndex(view);
        return view;
    }

    /** A new copy of an index trained apart is built under a shared lock, while queries go on
    (it decodes and adds every view), and replaces the index only if nothing changed the
    database meanwhile; after two such tries it is built under the lock alone. */
    void train() CV_OVERRIDE
    {
        for (int attempt = 0; attempt < 2; attempt++)
        {
            std::unique_ptr<DescriptorIndex> fresh;
            std::vector<int> rows;
            uint64 seen = 0;
            {
                std::shared_lock<ViewsMutex> lock(*stateMutex_);
                if (!rebuildsIndexTrainedApart())
                    break;
                seen = generation_;
                fresh = indexTrainedApartOfTheViews(rows);
            }
            std::unique_lock<ViewsMutex> lock(*stateMutex_);
            if (generation_ == seen)
            {
                generation_++;
                takeIndexTrainedApart(std::move(fresh), rows);
                return;
            }
        }
        std::unique_lock<ViewsMutex> lock = lockToChange();
        build(std::vector<uchar>());
    }

    /** Builds the index from every view that has descriptors and is not removed. A view whose
    descriptors live only in a FAISS index is read back from it first. The kd-tree is read from
    `kdTrees` instead, when given (a model's, see serialize()). */
    void build(const std::vector<uchar>& kdTrees)
    {
        if (kdTrees.empty() && growIndexInPlace())
            return;
        if (!indexTraining_.empty() && !userMatcher_)
        {
            std::vector<int> rows;
            std::unique_ptr<DescriptorIndex> fresh = indexTrainedApartOfTheViews(rows);
            takeIndexTrainedApart(std::move(fresh), rows);
            return;
        }
        std::vector<Mat> used;
        std::vector<int> usedViews;
        for (size_t v = 0; v < labels_.size(); v++)
        {
            const Mat d = getViewDescriptors((int)v);
            if (removed_[v])
                descriptors_[v].release();
            if (d.empty())
                continue;
            used.push_back(d);
            usedViews.push_back((int)v);
        }
        trained_ = false;  // until the new index is built: a throw below leaves the database untrained
        resetIndex();
        for (size_t v = 0; v < labels_.size(); v++)
            labelIds_.push_back(labelId(labels_[v]));
        if (used.empty())
        {
            if (!indexTraining_.empty() && !userMatcher_)
                index_ = trainedIndex();  // empty, for addView() to grow
            trained_ = true;
            return;
        }
        for (size_t k = 0; k < used.size(); k++)
            descriptors_[usedViews[k]] = used[k];
        if (userMatcher_ || (used[0].type() == CV_8U && indexDescription_.empty()))
            trainMatcher(used);
        else
        {
            Mat merged;
            vconcat(used, merged);
            if (indexDescription_.empty())
                index_ = createKdTreeIndex(merged, kdTrees);
            else
            {
                index_ = !indexTraining_.empty() ? trainedIndex()
                                                 : createFaissIndex(indexDescription_, indexParameters_, merged.type(),
                                                                    merged.cols, merged);
                index_->add(merged);
                merged.release();
            }
            int at = 0;
            for (size_t k = 0; k < used.size(); k++)
            {
                const int rows = used[k].rows;
                // The kd-tree searches the database's own storage; FAISS keeps its copy.
                descriptors_[usedViews[k]] = merged.empty() ? Mat() : merged.rowRange(at, at + rows);
                at += rows;
            }
        }
        for (size_t k = 0; k < used.size(); k++)
            indexView(usedViews[k], used[k].rows);
        findOtherLabelDistances();
        trained_ = true;
    }

    /** train() of an index trained apart: the views that wait join it, as addViewFeatures() would
    have added them, and its storage gives back its spare capacity. The rows of views removed since
    stay in it, skipped by every search, while they are at most kMaxRemovedShare of its rows; nothing
    is decoded or built again, so a database of many views trains without the memory of its raw
    descriptors. False, with nothing done, when the index must be built again. */
    bool growIndexInPlace()
    {
        if (!indexGrowsInPlace())
            return false;
        trained_ = false;  // until every view is in: a throw below leaves the database untrained
        for (size_t v = labelIds_.size(); v < labels_.size(); v++)
            labelIds_.push_back(labelId(labels_[v]));
        for (size_t v = 0; v < labels_.size(); v++)
            if (firstRow_[v] < 0 && !descriptors_[v].empty())
                addToIndex((int)v);
        index_->trim();
        findOtherLabelDistances();
        trained_ = true;
        return true;
    }

    //! Whether growIndexInPlace() applies: an index trained apart that can take the views that wait.
    bool indexGrowsInPlace() const
    {
        if (!index_ || indexOutdated_ || indexTraining_.empty() || userMatcher_ || !index_->canAdd())
            return false;
        int64 removedRows = 0;
        for (size_t k = 0; k < matcherView_.size(); k++)
            if (removed_[matcherView_[k]])
                removedRows += viewStart_[k + 1] - viewStart_[k];
        if (removedRows > kMaxRemovedShare * (viewStart_.empty() ? 0 : viewStart_.back()))
            return false;
        const int lastIndexed = matcherView_.empty() ? -1 : matcherView_.back();
        for (int v = 0; v < lastIndexed; v++)
            if (firstRow_[v] < 0 && !descriptors_[v].empty())
                return false;  // the index keeps its views in increasing order
        return true;
    }

    //! Whether train() builds a new copy of the index trained apart (a FAISS index, no matcher).
    bool rebuildsIndexTrainedApart() const
    {
        return !indexTraining_.empty() && !userMatcher_ && !indexGrowsInPlace();
    }

    /** A new copy of the index trained apart, given every view that is not removed one at a time
    (those the current index holds decoded from it), so that at most one view's raw descriptors
    are held beside the two indexes; `rows` is each view's row count in it. Reads the database
    only, so a shared lock suffices. */
    std::unique_ptr<DescriptorIndex> indexTrainedApartOfTheViews(std::vector<int>& rows) const
    {
        std::unique_ptr<DescriptorIndex> fresh = trainedIndex();
        rows.assign(labels_.size(), 0);
        for (size_t v = 0; v < labels_.size(); v++)
        {
            const Mat d = getViewDescriptors((int)v);
            if (d.empty())
                continue;
            fresh->add(d);
            rows[v] = d.rows;
        }
        fresh->trim();
        return fresh;
    }

    //! The database on `fresh`, from indexTrainedApartOfTheViews() of the views as they are.
    void takeIndexTrainedApart(std::unique_ptr<DescriptorIndex> fresh, const std::vector<int>& rows)
    {
        trained_ = false;
        resetIndex();
        index_ = std::move(fresh);
        for (size_t v = 0; v < labels_.size(); v++)
        {
            descriptors_[v].release();
            if (rows[v] > 0)
                indexView((int)v, rows[v]);
        }
        for (size_t v = 0; v < labels_.size(); v++)
            labelIds_.push_back(labelId(labels_[v]));
        findOtherLabelDistances();
        trained_ = true;
    }

    bool isTrained() const CV_OVERRIDE { return trained_; }

    void clear() CV_OVERRIDE
    {
        std::unique_lock<ViewsMutex> lock = lockToChange();
        keypoints_.clear();
        descriptors_.clear();
        labels_.clear();
        sizes_.clear();
        removed_.clear();
        firstRow_.clear();
        resetIndex();
        descType_ = trainingType_;  // the index trained apart stays, and with it its descriptors' type
        descCols_ = trainingCols_;
        trained_ = false;
    }

    bool empty() const CV_OVERRIDE { return labels_.empty(); }

    void removeView(int view) CV_OVERRIDE
    {
        std::unique_lock<ViewsMutex> lock = lockToChange();
        markRemoved(checkView(view));
    }

    int removeLabel(const String& label) CV_OVERRIDE
    {
        std::unique_lock<ViewsMutex> lock = lockToChange();
        int removed = 0;
        for (size_t v = 0; v < labels_.size(); v++)
            if (labels_[v] == label && !removed_[v])
            {
                markRemoved((int)v);
                removed++;
            }
        return removed;
    }

    bool isViewRemoved(int view) const CV_OVERRIDE { return removed_[checkView(view)] != 0; }

    String getIndex() const CV_OVERRIDE { return indexDescription_; }
    void setIndex(const String& description) CV_OVERRIDE
    {
        if (!description.empty() && !haveFaiss())
            CV_Error(Error::StsNotImplemented, "ViewDatabase::setIndex: this build has no FAISS (libfaiss-dev, "
                                               "RECOG3D_WITH_FAISS); only the default index (\"\") is available");
        std::unique_lock<ViewsMutex> lock = lockToChange();
        if (description != indexDescription_)
            setIndexTraining(std::vector<uchar>(), -1, 0);
        indexDescription_ = description;
        indexOutdated_ = true;
        trained_ = false;
    }
    void trainIndex(InputArray descriptors) CV_OVERRIDE
    {
        const Mat sample = descriptors.getMat();
        if (sample.empty())
        {
            std::unique_lock<ViewsMutex> lock = lockToChange();
            setIndexTraining(std::vector<uchar>(), -1, 0);
            trained_ = false;
            return;
        }
        if (indexDescription_.empty())
            CV_Error(Error::StsBadArg, "ViewDatabase::trainIndex: only a FAISS index (setIndex()) is trained apart "
                                       "from the views");
        CV_CheckEQ(sample.channels(), 1, "trainIndex: descriptors must be single-channel");
        CV_Check(sample.type(), sample.type() == CV_32F || sample.type() == CV_8U,
                 "trainIndex: descriptors must be CV_32F or CV_8U");
        if (sample.type() == CV_32F && !checkRange(sample))
            CV_Error(Error::StsBadArg, "trainIndex: descriptors contain NaN or Inf");
        const auto checkWidth = [&] {
            if (descType_ >= 0 && (sample.type() != descType_ || sample.cols != descCols_))
                CV_Error(Error::StsBadArg, "trainIndex: descriptor type/width differs from the views'");
        };
        {
            std::shared_lock<ViewsMutex> lock(*stateMutex_);
            checkWidth();
        }
        // Trained without the lock (minutes for a large inverted file): queries go on meanwhile.
        const std::vector<uchar> bytes = createFaissIndex(indexDescription_, indexParameters_, sample.type(),
                                                          sample.cols, sample)->serialize();
        std::unique_lock<ViewsMutex> lock = lockToChange();
        checkWidth();  // again: views may have come meanwhile
        setIndexTraining(bytes, sample.type(), sample.cols);
        trained_ = false;
    }
    bool isIndexTrainedApart() const CV_OVERRIDE { return !indexTraining_.empty(); }
    bool isIndexMapped() const CV_OVERRIDE
    {
        std::shared_lock<ViewsMutex> lock(*stateMutex_);
        return index_ && index_->mapped();
    }
    String getBuiltIndex() const CV_OVERRIDE
    {
        std::shared_lock<ViewsMutex> lock(*stateMutex_);
        return trained_ && index_ ? index_->description() : String();
    }
    String getIndexParameters() const CV_OVERRIDE { return indexParameters_; }
    void setIndexParameters(const String& parameters) CV_OVERRIDE
    {
        indexParameters_ = parameters;
        indexOutdated_ = true;
        trained_ = false;
    }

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

    RECOG3D_PARAMETER(int, MaxKeypoints, maxKeypoints_, value >= 0, "maxKeypoints must be >= 0 (0: no cap)")

    void match(InputArray queryDescriptors, std::vector<DMatch>& matches) const CV_OVERRIDE
    {
        std::shared_lock<ViewsMutex> lock(*stateMutex_);
        matchLocked(queryDescriptors, matches);
    }

    std::shared_lock<ViewsMutex> lockForQuery() const
    {
        return std::shared_lock<ViewsMutex>(*stateMutex_);
    }

    //! match() by a caller that holds lockForQuery().
    void matchLocked(InputArray queryDescriptors, std::vector<DMatch>& matches) const
    {
        matches.clear();
        if (!trained_)
            CV_Error(Error::StsError, "ViewDatabase::match: call train() first");
        Mat q = queryDescriptors.getMat();
        if (q.empty() || (!activeMatcher_ && !index_))
            return;
        if (q.type() != descType_ || q.cols != descCols_)
            CV_Error_(Error::StsBadArg, ("ViewDatabase::match: query descriptors are type %d x %d columns, the views "
                                         "were trained with type %d x %d",
                                         q.type(), q.cols, descType_, descCols_));
        if (q.type() == CV_32F && !checkRange(q))
            CV_Error(Error::StsBadArg, "ViewDatabase::match: query descriptors contain NaN or Inf");
        std::vector<std::vector<DMatch> > knn;
        searchKnn(q, std::max(knn_, 3 * labelsPerKeypoint_), knn);
        matches.reserve(knn.size());
        std::vector<size_t> firsts;
        for (const std::vector<DMatch>& nn : knn)
        {
            // The nearest neighbour of each of the first labelsPerKeypoint_ labels, each tested
            // against the nearest of the next label (without one among the k, the neighbour after
            // the last kept label's nearest).
            firsts.clear();
            for (size_t j = 0; j < nn.size() && (int)firsts.size() <= labelsPerKeypoint_; j++)
                if (std::none_of(firsts.begin(), firsts.end(),
                                 [&](size_t f) { return labelIds_[nn[f].imgIdx] == labelIds_[nn[j].imgIdx]; }))
                    firsts.push_back(j);
            if (firsts.empty())
                continue;
            const bool nextLabel = (int)firsts.size() > labelsPerKeypoint_;
            const size_t kept = nextLabel ? firsts.size() - 1 : firsts.size();
            const size_t after = firsts[kept - 1] + 1;
            const DMatch* reference = nextLabel ? &nn[firsts.back()] : after < nn.size() ? &nn[after] : 0;
            for (size_t f = 0; f < kept; f++)
            {
                const DMatch& m = nn[firsts[f]];
                if (reference && !(m.distance < ratio_ * reference->distance))
                    break;
                if (!otherLabelDistance_.empty() &&
                    !(m.distance < distinctiveness_ * otherLabelDistance_[m.imgIdx][m.trainIdx]))
                    continue;
                matches.push_back(m);
            }
        }
    }

    int getNumViews() const CV_OVERRIDE { return (int)labels_.size(); }
    String getLabel(int view) const CV_OVERRIDE { return labels_[checkView(view)]; }
    Size getViewSize(int view) const CV_OVERRIDE { return sizes_[checkView(view)]; }
    std::vector<KeyPoint> getViewKeypoints(int view) const CV_OVERRIDE { return keypoints_[checkView(view)]; }
    Mat getViewDescriptors(int view) const CV_OVERRIDE
    {
        checkView(view);
        if (removed_[view])
            return Mat();
        if (!descriptors_[view].empty() || firstRow_[view] < 0)
            return descriptors_[view];
        return index_->reconstruct(firstRow_[view], firstRow_[view] + (int)keypoints_[view].size());
    }
    const std::vector<std::vector<KeyPoint> >& viewKeypoints() const CV_OVERRIDE { return keypoints_; }
    const std::vector<Size>& viewSizes() const CV_OVERRIDE { return sizes_; }

    RECOG3D_PARAMETER(double, Ratio, ratio_, value > 0 && value <= 1, "ratio must be in (0, 1]")
    double getDistinctiveness() const CV_OVERRIDE { return distinctiveness_; }
    void setDistinctiveness(double ratio) CV_OVERRIDE
    {
        CV_Check(ratio, ratio == 0 || (ratio > 0 && ratio <= 1), "distinctiveness must be 0 (off) or in (0, 1]");
        distinctiveness_ = ratio;
        trained_ = false;
    }
    RECOG3D_PARAMETER(int, LabelsPerKeypoint, labelsPerKeypoint_, value >= 1 && value <= kMaxLabelsPerKeypoint,
                      "labelsPerKeypoint must be in [1, 100]")
    RECOG3D_PARAMETER(int, Knn, knn_, value >= 2 && value <= kMaxKnn, "knn must be in [2, 300]")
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

    void write(FileStorage& fs) const CV_OVERRIDE { writeModel(fs, String(), String()); }

    /** write(), with the views' keypoints and descriptors, and a FAISS index or the kd-tree's
    trees, in the data file `dataPath` instead of inside `fs` when that is not empty; the model
    names the file `dataName`. */
    void writeModel(FileStorage& fs, const String& dataPath, const String& dataName) const
    {
        std::shared_lock<ViewsMutex> lock(*stateMutex_);
        writeFormatHeader(fs, getDefaultName(), kDatabaseFormatVersion);
        fs << "ratio" << ratio_ << "knn" << knn_ << "labelsPerKeypoint" << labelsPerKeypoint_ << "maxKeypoints"
           << maxKeypoints_ << "distinctiveness" << distinctiveness_ << "indexDescription" << indexDescription_
           << "indexParameters" << indexParameters_;
        fs << "features" << String(features_->getDefaultName());
        fs << "featureParameters" << "{";
        features_->write(fs);
        fs << "}";
        std::unique_ptr<DataWriter> data(dataPath.empty() ? nullptr : new DataWriter(dataPath));
        // A FAISS index is stored as it is, and the views it holds are written without descriptors.
        const bool kdTree = index_ && indexDescription_.empty();
        const std::vector<uchar> bytes = index_ && !kdTree ? index_->serialize() : std::vector<uchar>();
        fs << "views" << "[";
        for (size_t v = 0; v < labels_.size(); v++)
        {
            fs << "{" << "label" << labels_[v] << "size" << sizes_[v] << "count" << (int)keypoints_[v].size();
            if (removed_[v])
                fs << "removed" << 1;
            const bool inIndex = !bytes.empty() && firstRow_[v] >= 0;
            Mat desc = inIndex ? Mat() : getViewDescriptors((int)v);
            if (!desc.isContinuous())
                desc = desc.clone();
            if (data)
            {
                fs << "descriptorRows" << desc.rows;
                data->bind((int)keypoints_[v].size());
                data->bind(desc.rows);
                data->write(keypoints_[v].data(), keypoints_[v].size() * sizeof(KeyPoint));
                data->write(desc.data, desc.total() * desc.elemSize());
            }
            else
                fs << "keypoints" << keypoints_[v] << "descriptors" << desc;
            fs << "}";
        }
        fs << "]";
        if (!indexTraining_.empty())
        {
            fs << "indexTraining" << "{" << "type" << trainingType_ << "cols" << trainingCols_;
            writeBytes(fs, indexTraining_, data.get());
            fs << "}";
        }
        // The kd-tree's trees follow the views when they index exactly the views written: trained,
        // and no view removed since.
        bool kdTrees = data && kdTree && trained_;
        for (int v : matcherView_)
            kdTrees = kdTrees && !removed_[v];
        if (data)
        {
            data->bind(descType_);
            data->bind(descCols_);
            data->bind((int)kdTrees);
        }
        if (kdTrees)
        {
            const std::vector<uchar> trees = index_->serialize();
            data->write(trees.data(), trees.size());
        }
        // What precedes a FAISS index in the data file, for a load() that maps the index (not
        // read, so not checksummed).
        const String viewsSum = data ? data->sum() : String();
        if (!bytes.empty())
        {
            fs << "indexData" << "{" << "trained" << (int)trained_ << "type" << descType_ << "cols" << descCols_;
            fs << "views" << matcherView_ << "starts" << viewStart_;
            if (data)
                data->write(bytes.data(), bytes.size());  // the rest of the data file
            else
                writeBytes(fs, bytes, nullptr);
            fs << "}";
        }
        if (!data)
            return;
        // The name beside the model, and the whole path for a read() that does not know the model's folder.
        fs << "data" << "{" << "file" << dataName << "type" << descType_ << "cols" << descCols_ << "kdTrees"
           << (int)kdTrees << "checksum" << data->finish() << "viewsChecksum" << viewsSum << "path"
           << utils::fs::canonical(dataPath) << "}";
    }

    /** Validates everything into a new database first and takes its contents only then, so a
    throw leaves this one as it was. The detector is the caller's when one was given (create(),
    setFeature2D()), and a model of another detector is refused; else it is the model's. */
    void read(const FileNode& fn) CV_OVERRIDE { readModel(fn, String(), false); }

    /** read(), with a data or index file's name resolved against `modelDir` ("" or ending in a
    separator); with `mapIndex`, a FAISS index in the data file is mapped (mapFaissIndex()) when
    the model states the checksum of what precedes it, and read whole otherwise. */
    void readModel(const FileNode& fn, const String& modelDir, bool mapIndex)
    {
        checkFormatHeader(fn, getDefaultName(), kDatabaseFormatVersion);
        ViewDatabaseImpl next(readFeatures(fn), userMatcher_, ratio_, knn_);
        next.featuresGiven_ = featuresGiven_;
        next.setDistinctiveness(readOr(fn, "distinctiveness", 0.));  // format 2 and older: off
        next.setRatio(readOr(fn, "ratio", ratio_));
        next.setKnn(readOr(fn, "knn", knn_));
        next.setLabelsPerKeypoint(readOr(fn, "labelsPerKeypoint", 1));
        next.setMaxKeypoints(readOr(fn, "maxKeypoints", maxKeypoints_));
        next.setIndex(readOr(fn, "indexDescription", String()));  // format 3 and older: the kd-tree
        next.setIndexParameters(readOr(fn, "indexParameters", String()));
        FileNode views = fn["views"];
        if (!views.isNone() && !views.isSeq())
            CV_Error(Error::StsParseError, "ViewDatabase::read: 'views' must be a sequence");
        const FileNode dataNode = fn["data"];
        std::unique_ptr<DataReader> data;
        int dataType = -1, dataCols = 0, kdTrees = 0;
        String file;
        if (!dataNode.empty())
        {
            file = modelDir + readOr(dataNode, "file", String());
            const String path = readOr(dataNode, "path", String());
            if (modelDir.empty() && !path.empty() && !utils::fs::exists(file))
                file = path;
            data.reset(new DataReader(file));
            readRequired(dataNode, "type", dataType);
            readRequired(dataNode, "cols", dataCols);
            kdTrees = readOr(dataNode, "kdTrees", 0);
            if ((dataType != -1 || dataCols != 0) &&
                ((dataType != CV_32F && dataType != CV_8U) || dataCols <= 0 || dataCols > kMaxDescriptorCols))
                CV_Error(Error::StsParseError, "ViewDatabase::read: the data file's descriptor type is malformed");
        }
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
            if (data)
                readViewData(*data, vn, count, dataType, dataCols, kps, desc);
            else
            {
                readRequired(vn, "keypoints", kps);
                readRequired(vn, "descriptors", desc);
            }
            if (count != (int)kps.size() || (!desc.empty() && desc.rows != count))
                CV_Error_(Error::StsParseError, ("ViewDatabase::read: view %d claims %d keypoints, holds %d keypoints "
                                                 "and %d descriptors",
                                                 next.getNumViews(), count, (int)kps.size(), desc.rows));
            // As stored: the keypoint cap applies to views as they are added, and the stored
            // kd-trees or FAISS index hold each view's rows.
            next.checkViewFeatures(kps, desc, size);
            next.appendView(kps, desc, label, size);
            if (readOr(vn, "removed", 0))
                next.markRemoved(next.getNumViews() - 1);
        }
        const FileNode training = fn["indexTraining"];
        if (!training.empty())
            next.readIndexTraining(training, data.get());
        std::vector<uchar> indexBytes;
        const String viewsSum = readOr(dataNode, "viewsChecksum", String());
        const bool map = data && mapIndex && !fn["indexData"].empty() && !viewsSum.empty();
        size_t mapFrom = 0;
        if (data)
        {
            data->bind(dataType);
            data->bind(dataCols);
            data->bind(kdTrees);
            mapFrom = data->offset();
            if (!map)
                indexBytes = data->rest();
            data->verify(map ? viewsSum : readOr(dataNode, "checksum", String()), map);
        }
        if (kdTrees)
        {
            if (!fn["indexData"].empty() || !next.indexDescription_.empty() || indexBytes.empty())
                CV_Error(Error::StsParseError, "ViewDatabase::read: the model's kd-trees are malformed or missing");
            next.build(indexBytes);
        }
        else
            next.readIndex(fn["indexData"], modelDir, data ? &indexBytes : nullptr, map ? file : String(), mapFrom);
        for (int v = 0; v < next.getNumViews(); v++)
            if (!next.keypoints_[v].empty() && next.descriptors_[v].empty() && next.firstRow_[v] < 0)
                CV_Error_(Error::StsParseError, ("ViewDatabase::read: view %d has keypoints but no descriptors", v));
        next.stateMutex_ = stateMutex_;  // a query waiting on this database's lock keeps it
        std::unique_lock<ViewsMutex> lock = lockToChange();
        next.generation_ = generation_;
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

    /** A view's keypoints and descriptors from a model's data file; `count` is the view's, the
    descriptors' type and width the data file's. */
    static void readViewData(DataReader& data, const FileNode& vn, int count, int type, int cols,
                             std::vector<KeyPoint>& kps, Mat& desc)
    {
        int rows = -1;
        readRequired(vn, "descriptorRows", rows);
        if (count < 0 || (rows != 0 && (rows != count || type < 0)))
            CV_Error(Error::StsParseError, "ViewDatabase::read: a view's keypoint or descriptor count is malformed");
        std::vector<KeyPoint> k;  // filled only after its bytes are known to be there
        Mat d;
        data.bind(count);
        data.bind(rows);
        data.check((size_t)count * sizeof(KeyPoint) + (rows > 0 ? (size_t)rows * cols * CV_ELEM_SIZE(type) : 0));
        k.resize(count);
        data.read(k.data(), k.size() * sizeof(KeyPoint));
        if (rows > 0)
        {
            d.create(rows, cols, type);
            data.read(d.data, d.total() * d.elemSize());
        }
        kps.swap(k);
        desc = d;
    }

    /** The FAISS index of a model (its "indexData" node, or the file it names, or the rest of
    the model's data file, `dataBytes`, or mapped from `mapFile` at `mapFrom`), checked against
    the views read before it: the checksum, the engine's type and width, and each indexed view's
    row count. */
    void readIndex(const FileNode& node, const String& modelDir, std::vector<uchar>* dataBytes, const String& mapFile,
                   size_t mapFrom)
    {
        if (node.empty())
        {
            if (dataBytes && !dataBytes->empty())
                CV_Error(Error::StsParseError, "ViewDatabase::read: the data file holds more than the model's views");
            return;
        }
        if (!node.isMap())
            CV_Error(Error::StsParseError, "ViewDatabase::read: 'indexData' must be a map");
        std::vector<int> views, starts;
        String sum;
        int type = -1, cols = 0;
        readRequired(node, "type", type);
        readRequired(node, "cols", cols);
        readRequired(node, "views", views);
        readRequired(node, "starts", starts);
        const String file = readOr(node, "file", String());
        std::vector<uchar> bytes;
        if (dataBytes)  // the data file's checksum covered it (or, mapped, the index is not read: none)
            bytes.swap(*dataBytes);
        else if (file.empty())
            bytes = readBytes(node, nullptr);
        else  // format 5
        {
            readRequired(node, "checksum", sum);
            size_t size = 0;
            std::ifstream in = openDataFile(modelDir + file, kIndexFileMagic, size);
            bytes.resize(size);
            if (!in.read((char*)bytes.data(), bytes.size()))
                CV_Error_(Error::StsParseError, ("ViewDatabase::read: cannot read %s", file.c_str()));
            if (checksum(bytes) != sum)
                CV_Error(Error::StsParseError, "ViewDatabase::read: the stored index does not match its checksum "
                                               "(a damaged or foreign index)");
        }
        if (starts.size() != views.size() + 1 || starts[0] != 0)
            CV_Error(Error::StsParseError, "ViewDatabase::read: the index's view ranges are malformed");
        if (descType_ >= 0 && (type != descType_ || cols != descCols_))
            CV_Error(Error::StsParseError, "ViewDatabase::read: the index's descriptors differ from the views'");
        for (size_t k = 0; k < views.size(); k++)
        {
            const int v = views[k];
            if (v < 0 || v >= getNumViews() || (k > 0 && v <= views[k - 1]) || starts[k + 1] < starts[k] ||
                !descriptors_[v].empty() || (!removed_[v] && starts[k + 1] - starts[k] != (int)keypoints_[v].size()))
                CV_Error_(Error::StsParseError, ("ViewDatabase::read: the index does not hold view %d's keypoints", v));
        }
        std::unique_ptr<DescriptorIndex> index =
            mapFile.empty() ? readFaissIndex(std::move(bytes), indexDescription_, indexParameters_, type, cols)
                            : mapFaissIndex(mapFile, mapFrom, indexDescription_, indexParameters_, type, cols);
        if (index->rows() != starts.back())
            CV_Error_(Error::StsParseError, ("ViewDatabase::read: the index holds %d descriptors, its views %d",
                                             index->rows(), starts.back()));
        index_ = std::move(index);
        indexOutdated_ = !readOr(node, "trained", 0);  // an untrained model's index may predate its settings
        descType_ = type;
        descCols_ = cols;
        for (size_t k = 0; k < views.size(); k++)
            indexView(views[k], starts[k + 1] - starts[k]);
        if (readOr(node, "trained", 0))
        {
            for (size_t v = 0; v < labels_.size(); v++)
                labelIds_.push_back(labelId(labels_[v]));
            findOtherLabelDistances();
            trained_ = true;
        }
    }

    //! The index trained apart (trainIndex()) from its node, which must fit the model's index and views.
    void readIndexTraining(const FileNode& node, DataReader* data)
    {
        int type = -1, cols = 0;
        readRequired(node, "type", type);
        readRequired(node, "cols", cols);
        std::vector<uchar> bytes = readBytes(node, data);
        if (indexDescription_.empty() || (type != CV_32F && type != CV_8U) || cols <= 0 || cols > kMaxDescriptorCols ||
            (descType_ >= 0 && (type != descType_ || cols != descCols_)))
            CV_Error(Error::StsParseError, "ViewDatabase::read: the index trained apart is malformed or does not fit "
                                           "the model's views");
        if (faissIndexRows(bytes, type, cols) != 0)
            CV_Error(Error::StsParseError, "ViewDatabase::read: the index trained apart holds descriptors");
        setIndexTraining(std::move(bytes), type, cols);
    }

    void checkViewFeatures(const std::vector<KeyPoint>& keypoints, const Mat& desc, Size imageSize) const
    {
        CV_CheckGT(imageSize.width, 0, "addViewFeatures: imageSize must be positive");
        CV_CheckGT(imageSize.height, 0, "addViewFeatures: imageSize must be positive");
        if (!desc.empty())
        {
            CV_CheckEQ(desc.channels(), 1, "addViewFeatures: descriptors must be single-channel");
            CV_Check(desc.type(), desc.type() == CV_32F || desc.type() == CV_8U,
                     "addViewFeatures: descriptors must be CV_32F or CV_8U");
            if (desc.type() == CV_32F && !checkRange(desc))
                CV_Error(Error::StsBadArg, "addViewFeatures: descriptors contain NaN or Inf");
            if (descType_ >= 0 && (desc.type() != descType_ || desc.cols != descCols_))
                CV_Error(Error::StsBadArg, "addViewFeatures: descriptor type/width differs from earlier views");
        }
        for (const KeyPoint& k : keypoints)
            if (!std::isfinite(k.pt.x) || !std::isfinite(k.pt.y) || !std::isfinite(k.size) || !std::isfinite(k.angle))
                CV_Error(Error::StsBadArg, "addViewFeatures: keypoints contain NaN or Inf");
    }

    int appendView(const std::vector<KeyPoint>& keypoints, const Mat& desc, const String& label, Size imageSize)
    {
        if (!desc.empty() && descType_ < 0)
        {
            descType_ = desc.type();
            descCols_ = desc.cols;
        }
        keypoints_.push_back(keypoints);
        descriptors_.push_back(desc);
        labels_.push_back(label);
        sizes_.push_back(imageSize);
        removed_.push_back(0);
        firstRow_.push_back(-1);
        if (trained_)
            labelIds_.push_back(labelId(label));
        return (int)labels_.size() - 1;
    }

    //! Keeps `bytes`, an empty FAISS index trained apart from the views (trainIndex()), or drops it ({}, -1, 0).
    void setIndexTraining(std::vector<uchar> bytes, int type, int cols)
    {
        indexOutdated_ = true;
        indexTraining_.swap(bytes);
        trainingType_ = type;
        trainingCols_ = cols;
        // Views with descriptors keep their type (which a training must have); without any, it is the training's.
        if (std::all_of(keypoints_.begin(), keypoints_.end(), [](const std::vector<KeyPoint>& k) { return k.empty(); }))
        {
            descType_ = type;
            descCols_ = cols;
        }
    }

    //! An empty copy of the index trained apart.
    std::unique_ptr<DescriptorIndex> trainedIndex() const
    {
        return readFaissIndex(indexTraining_, indexDescription_, indexParameters_, trainingType_, trainingCols_);
    }

    int labelId(const String& label)
    {
        return labelIndex_.insert(std::make_pair(label, (int)labelIndex_.size())).first->second;
    }

    /** Adds the view's descriptors to the index, which then holds them alone. An add that throws
    may leave part of them in it: the database is then untrained, and train() builds it again. */
    void addToIndex(int view)
    {
        try
        {
            index_->add(descriptors_[view]);
        }
        catch (...)
        {
            indexOutdated_ = true;
            trained_ = false;
            throw;
        }
        indexView(view, descriptors_[view].rows);
        descriptors_[view].release();
    }

    //! The view's descriptors are the next `rows` rows of the index (or the matcher's next image).
    void indexView(int view, int rows)
    {
        if (viewStart_.empty())
            viewStart_.push_back(0);
        firstRow_[view] = viewStart_.back();
        matcherView_.push_back(view);
        viewStart_.push_back(viewStart_.back() + rows);
    }

    void resetIndex()
    {
        index_.reset();
        indexOutdated_ = false;  // the next one is built from what is set now
        activeMatcher_.release();
        lockMatcher_ = false;
        matcherView_.clear();
        viewStart_.clear();
        labelIds_.clear();
        labelIndex_.clear();
        otherLabelDistance_.clear();
        firstRow_.assign(labels_.size(), -1);
    }

    //! A clone of the caller's matcher, or the default binary one, trained on the views' descriptors.
    void trainMatcher(const std::vector<Mat>& used)
    {
        // FLANN's randomised kd-trees draw from cv::theRNG() (a FlannBasedMatcher given): a fixed
        // seed makes training repeatable; the caller's generator state is restored afterwards.
        const RNG saved = theRNG();
        theRNG() = RNG(0x5eed);
        try
        {
            activeMatcher_ = userMatcher_ ? userMatcher_->clone(true)
                                          : Ptr<DescriptorMatcher>(BFMatcher::create(binaryNorm()));
            activeMatcher_->add(used);
            activeMatcher_->train();
        }
        catch (...)
        {
            theRNG() = saved;
            throw;
        }
        theRNG() = saved;
        // OpenCV's two matchers only read their state in knnMatch() once trained; any
        // other class is called under a lock (see the class description).
        const DescriptorMatcher& trained = *activeMatcher_;
        const std::type_info& type = typeid(trained);
        lockMatcher_ = type != typeid(BFMatcher) && type != typeid(FlannBasedMatcher);
    }

    /** The k (wantedK, at most the database's size) nearest training descriptors of each row of q,
    as DMatch with imgIdx the view. Neighbours in removed views are left out, and a row left
    with fewer than k is searched again with 4x as many, so that the ratio test sees what an
    index without those views would give. */
    void searchKnn(const Mat& q, int wantedK, std::vector<std::vector<DMatch> >& knn) const
    {
        // FLANN refuses k above the index size (a database of one or two keypoints).
        const int total = viewStart_.empty() ? 0 : viewStart_.back();
        const int k = std::min(wantedK, total);
        knn.assign(q.rows, std::vector<DMatch>());
        if (k <= 0)
            return;
        std::vector<int> rows;
        Mat part = q;
        for (int wanted = k;; wanted = std::min(4 * wanted, total))
        {
            std::vector<std::vector<DMatch> > found;
            searchIndex(part, wanted, found);
            std::vector<int> again;
            for (size_t i = 0; i < found.size(); i++)
            {
                std::vector<DMatch>& nn = found[i];
                const size_t all = nn.size();
                nn.erase(std::remove_if(nn.begin(), nn.end(), [&](const DMatch& m) { return removed_[m.imgIdx]; }),
                         nn.end());
                const int row = rows.empty() ? (int)i : rows[i];
                if ((int)nn.size() < k && nn.size() < all && wanted < total)
                {
                    again.push_back(row);
                    continue;
                }
                if ((int)nn.size() > k)
                    nn.resize(k);
                for (DMatch& m : nn)
                    m.queryIdx = row;
                knn[row].swap(nn);
            }
            if (again.empty())
                return;
            rows.swap(again);
            part = selectRows(q, rows);
        }
    }

    //! The k nearest rows of the index or matcher for each row of q, removed views included,
    //! as DMatch with imgIdx the view.
    void searchIndex(const Mat& q, int k, std::vector<std::vector<DMatch> >& knn) const
    {
        if (index_)
        {
            Mat indices, distances;
            index_->search(q, k, indices, distances);
            knn.assign(q.rows, std::vector<DMatch>());
            for (int i = 0; i < q.rows; i++)
            {
                knn[i].reserve(k);
                for (int j = 0; j < k; j++)
                {
                    const int row = indices.at<int>(i, j);
                    if (row < 0)
                        continue;
                    const int m = (int)(std::upper_bound(viewStart_.begin(), viewStart_.end(), row) -
                                        viewStart_.begin()) - 1;
                    knn[i].push_back(DMatch(i, row - viewStart_[m], matcherView_[m], distances.at<float>(i, j)));
                }
            }
            return;
        }
        {
            std::unique_lock<std::mutex> lock(*matcherMutex_, std::defer_lock);
            if (lockMatcher_)
                lock.lock();
            knn.clear();  // OpenCV's matchers append to it
            activeMatcher_->knnMatch(q, knn, k);
        }
        for (std::vector<DMatch>& nn : knn)
            for (DMatch& m : nn)
                m.imgIdx = matcherView_[m.imgIdx];
    }

    /** With distinctiveness on: each training keypoint's distance to the nearest descriptor of
    another label among its k neighbours (+inf when there is none), by view. Off, or with one
    label, there is nothing to compare and nothing is stored. */
    void findOtherLabelDistances()
    {
        otherLabelDistance_.clear();
        if (distinctiveness_ <= 0 || matcherView_.empty() || labelIndex_.size() < 2)
            return;
        std::vector<std::vector<float> > distance(labels_.size());
        for (int v : matcherView_)
        {
            const Mat d = getViewDescriptors(v);
            distance[v].assign(d.rows, std::numeric_limits<float>::infinity());
            std::vector<std::vector<DMatch> > knn;
            searchKnn(d, knn_, knn);
            for (size_t i = 0; i < knn.size(); i++)
                for (const DMatch& n : knn[i])
                    if (labelIds_[n.imgIdx] != labelIds_[v])
                    {
                        distance[v][i] = n.distance;
                        break;
                    }
        }
        otherLabelDistance_.swap(distance);
    }

    //! The database's lock, held alone to change it: the change is counted (generation_).
    std::unique_lock<ViewsMutex> lockToChange()
    {
        std::unique_lock<ViewsMutex> lock(*stateMutex_);
        generation_++;
        return lock;
    }

    //! removeView() under the caller's lock.
    void markRemoved(int view)
    {
        removed_[view] = 1;
        keypoints_[view].clear();
        if (firstRow_[view] < 0)
            descriptors_[view].release();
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
    // Queries (match(), lockForQuery()) share it; adding, removing, training, clear() and read()
    // take it alone, so a query sees the database before or after each of those, never between.
    std::shared_ptr<ViewsMutex> stateMutex_ = std::make_shared<ViewsMutex>();
    std::unique_ptr<DescriptorIndex> index_;  // no matcher: the kd-tree, or FAISS
    String indexDescription_;         // empty: the kd-tree (float) or brute force (binary)
    String indexParameters_;
    double ratio_;
    int knn_;
    int labelsPerKeypoint_ = 1;
    double distinctiveness_ = 0.;     // the training-side ratio, 0: off
    // With distinctiveness on, by view: each keypoint's distance to the nearest other label.
    std::vector<std::vector<float> > otherLabelDistance_;
    // By view. descriptors_ is empty for a view that only the FAISS index holds (firstRow_ >= 0).
    std::vector<std::vector<KeyPoint> > keypoints_;
    std::vector<Mat> descriptors_;
    std::vector<String> labels_;
    std::vector<Size> sizes_;
    std::vector<uchar> removed_;
    std::vector<int> firstRow_;       // the view's first row in the index or matcher, -1: none
    std::vector<int> labelIds_;       // while trained
    std::map<String, int> labelIndex_;
    // The index's (or matcher's) views in row order, and their first rows, then the total.
    std::vector<int> matcherView_;
    std::vector<int> viewStart_;
    int descType_ = -1;
    int descCols_ = 0;
    // trainIndex(): the FAISS index trained apart, empty, as FAISS writes it, and its descriptors' type.
    std::vector<uchar> indexTraining_;
    int trainingType_ = -1;
    int trainingCols_ = 0;
    int maxKeypoints_ = 100000;
    bool indexOutdated_ = false;  // setIndex(), setIndexParameters() or a training since index_ was made
    uint64 generation_ = 0;       // the changes made under lockToChange()
    bool trained_;
};

} // namespace

namespace recog3d {

void writeDatabase(const ViewDatabase& db, FileStorage& fs, const String& dataPath, const String& dataName)
{
    const ViewDatabaseImpl* impl = dynamic_cast<const ViewDatabaseImpl*>(&db);
    if (impl)
        impl->writeModel(fs, dataPath, dataName);
    else
        db.write(fs);
}

std::shared_lock<ViewsMutex> lockForQuery(const ViewDatabase& db)
{
    const ViewDatabaseImpl* impl = dynamic_cast<const ViewDatabaseImpl*>(&db);
    return impl ? impl->lockForQuery() : std::shared_lock<ViewsMutex>();
}

void matchLocked(const ViewDatabase& db, InputArray queryDescriptors, std::vector<DMatch>& matches)
{
    const ViewDatabaseImpl* impl = dynamic_cast<const ViewDatabaseImpl*>(&db);
    if (impl)
        impl->matchLocked(queryDescriptors, matches);
    else
        db.match(queryDescriptors, matches);
}

void readDatabase(ViewDatabase& db, const FileNode& fn, const String& modelDir, bool mapIndex)
{
    ViewDatabaseImpl* impl = dynamic_cast<ViewDatabaseImpl*>(&db);
    if (impl)
        impl->readModel(fn, modelDir, mapIndex);
    else
        db.read(fn);
}

} // namespace recog3d

Ptr<ViewDatabase> ViewDatabase::create(const Ptr<Feature2D>& features, const Ptr<DescriptorMatcher>& matcher,
                                       double ratio, int knn)
{
    return makePtr<ViewDatabaseImpl>(features, matcher, ratio, knn);
}

} // namespace cv
