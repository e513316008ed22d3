// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// The default engine for float descriptors: FLANN's randomised kd-trees on the
// database's own storage. cvflann's index API, not cv::flann::Index (which copies its
// data): the database holds 1.57x the raw descriptors, against 3.6x through
// FlannBasedMatcher (doc/perf.md, Recognize), with the same matches
// (Recog3D_ViewDatabase.default_kd_tree_matches_flann_based_matcher).
#include "precomp.hpp"
#include "descriptor_index.hpp"

#include <opencv2/flann.hpp>

#include <cstdio>

namespace cv {
namespace recog3d {
namespace {

class KdTreeIndex CV_FINAL : public DescriptorIndex
{
public:
    KdTreeIndex(const Mat& data, const std::vector<uchar>& trees) : data_(data)
    {
        CV_Assert(data_.type() == CV_32F && data_.isContinuous());
        const cvflann::Matrix<float> rows(data_.ptr<float>(), (size_t)data_.rows, (size_t)data_.cols);
        tree_.reset(new Tree(rows, cvflann::KDTreeIndexParams(4)));
        if (!trees.empty())
        {
            readTrees(trees);
            return;
        }
        // FLANN's randomised kd-trees draw from cv::theRNG(): a fixed seed makes training
        // repeatable; the caller's generator state is restored afterwards.
        const RNG saved = theRNG();
        theRNG() = RNG(0x5eed);
        try
        {
            tree_->buildIndex();
        }
        catch (...)
        {
            theRNG() = saved;
            throw;
        }
        theRNG() = saved;
    }

    bool canAdd() const CV_OVERRIDE { return false; }
    void add(const Mat&) CV_OVERRIDE { CV_Error(Error::StsNotImplemented, "the kd-tree cannot grow; rebuild it"); }

    /** 64 checks, in blocks of rows (forRowBlocks(); cvflann searches one row at a time, with
    its own result set). */
    void search(const Mat& queryIn, int k, Mat& indices, Mat& distances) const CV_OVERRIDE
    {
        const Mat query = queryIn.isContinuous() ? queryIn : queryIn.clone();
        indices.create(query.rows, k, CV_32S);
        distances.create(query.rows, k, CV_32F);
        forRowBlocks(query.rows, [&](int begin, int end) {
            const size_t n = (size_t)(end - begin);
            const cvflann::Matrix<float> q((float*)query.ptr<float>(begin), n, (size_t)query.cols);
            cvflann::Matrix<int> idx(indices.ptr<int>(begin), n, (size_t)k);
            cvflann::Matrix<float> dst(distances.ptr<float>(begin), n, (size_t)k);
            tree_->knnSearch(q, idx, dst, k, cvflann::SearchParams(64));
        });
        cv::sqrt(distances, distances);  // cvflann's L2 is squared
    }

    int rows() const CV_OVERRIDE { return data_.rows; }
    String description() const CV_OVERRIDE { return String(); }
    Mat reconstruct(int begin, int end) const CV_OVERRIDE { return data_.rowRange(begin, end); }
    //! FLANN's header (which names the data's size) and trees, as cvflann writes them to a file.
    std::vector<uchar> serialize() const CV_OVERRIDE
    {
        TempFile f;
        cvflann::save_header(f.file, *tree_);
        tree_->saveIndex(f.file);
        std::vector<uchar> bytes((size_t)std::ftell(f.file));
        std::rewind(f.file);
        if (std::fread(bytes.data(), 1, bytes.size(), f.file) != bytes.size())
            CV_Error(Error::StsError, "KdTreeIndex: cannot read back the serialised trees");
        return bytes;
    }

private:
    //! cvflann reads and writes a FILE*: a temporary file, closed (and so removed) with this.
    struct TempFile
    {
        FILE* file = std::tmpfile();
        TempFile()
        {
            if (!file)
                CV_Error(Error::StsError, "KdTreeIndex: cannot create a temporary file for the trees");
        }
        ~TempFile() { std::fclose(file); }
    };

    void readTrees(const std::vector<uchar>& bytes)
    {
        TempFile f;
        if (std::fwrite(bytes.data(), 1, bytes.size(), f.file) != bytes.size())
            CV_Error(Error::StsError, "KdTreeIndex: cannot write the trees to a temporary file");
        std::rewind(f.file);
        const cvflann::IndexHeader header = cvflann::load_header(f.file);
        if (header.data_type != cvflann::FLANN_FLOAT32 || header.index_type != cvflann::FLANN_INDEX_KDTREE ||
            header.rows != (size_t)data_.rows || header.cols != (size_t)data_.cols)
            CV_Error(Error::StsParseError, "KdTreeIndex: the stored trees are not trees over these descriptors");
        tree_->loadIndex(f.file);
    }

    typedef cvflann::Index<cvflann::L2<float> > Tree;
    Mat data_;
    std::unique_ptr<Tree> tree_;
};

} // namespace

std::unique_ptr<DescriptorIndex> createKdTreeIndex(const Mat& data, const std::vector<uchar>& trees)
{
    return std::unique_ptr<DescriptorIndex>(new KdTreeIndex(data, trees));
}

} // namespace recog3d
} // namespace cv
