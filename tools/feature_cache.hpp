// A folder of what a scale run computes for the images that are not the measured set's: the
// features of distractor and index training images, one file per image, and the FAISS index
// trained on the latter. Each file is named by a hash of what it depends on (the image file's
// bytes and the detector's settings; the training sample and the database's settings), so
// that a changed input misses the cache instead of reading what it did not give.
#ifndef RECOG3D_FEATURE_CACHE_HPP
#define RECOG3D_FEATURE_CACHE_HPP

#include "tool_common.hpp"

#include <opencv2/core/utils/filesystem.hpp>

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <iterator>

namespace recog3d_samples {

class FeatureCache
{
public:
    //! No cache where `folder` is empty; else the folder (created) for the features `db` extracts.
    FeatureCache(const std::string& folder, const cv::Ptr<cv::ViewDatabase>& db) : folder_(folder)
    {
        if (folder_.empty())
            return;
        cv::utils::fs::createDirectories(folder_);
        // What decides the features: the detector's class and settings, the keypoint cap, OpenCV.
        cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
        db->getFeature2D()->write(fs);
        settings_ = db->getFeature2D()->getDefaultName() + "\n" + fs.releaseAndGetString() + "\n" +
                    std::to_string(db->getMaxKeypoints()) + "\n" + CV_VERSION;
    }

    /** The features of the image at `path`, as `db->detectAndCompute()` gives them: read from the
    cache when it has them, else extracted (and written to the cache when there is one). */
    void get(const cv::Ptr<cv::ViewDatabase>& db, const std::string& path, std::vector<cv::KeyPoint>& keypoints,
             cv::Mat& descriptors, cv::Size& size)
    {
        std::ifstream in(path, std::ios::binary);
        const std::vector<uchar> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        const std::string cached = folder_.empty() ? "" : cachePath(bytes);
        if (!cached.empty() && read(cached, keypoints, descriptors, size))
        {
            hits_++;
            return;
        }
        const cv::Mat image = bytes.empty() ? cv::Mat() : cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
        if (image.empty())
            CV_Error(cv::Error::StsError, "cannot read image " + path);
        size = image.size();
        db->detectAndCompute(image, keypoints, descriptors);
        if (!cached.empty())
            write(cached, keypoints, descriptors, size);
    }

    //! How many get() calls the cache answered.
    int hits() const { return hits_; }

    /** Where the cache keeps `db` trained apart on `sample` (ViewDatabase::trainIndex()), for `db`'s
    settings as they are now but its search parameters, which may differ between runs; empty when
    there is no cache. */
    std::string trainedIndexPath(const cv::Ptr<cv::ViewDatabase>& db, const cv::Mat& sample) const
    {
        if (folder_.empty())
            return "";
        const cv::String parameters = db->getIndexParameters();
        db->setIndexParameters("");
        cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
        db->write(fs);
        db->setIndexParameters(parameters);
        const std::string settings = settings_ + "\n" + fs.releaseAndGetString();
        const cv::Mat rows = sample.isContinuous() ? sample : sample.clone();
        const uint64_t h = fnv1a((const uchar*)settings.data(), settings.size(),
                                 fnv1a(rows.data, rows.total() * rows.elemSize()));
        char name[40];
        std::snprintf(name, sizeof(name), "%016llx.index.yml", (unsigned long long)h);
        return joinPath(folder_, name);
    }

    /** Reads the database at `path` (writeTrainedIndex()) into `db` and gives it back its search
    parameters; false, leaving `db` as it was (read() has the strong guarantee), when there is no
    such file or it does not read, so that a damaged one is trained and written again. */
    static bool readTrainedIndex(const std::string& path, const cv::Ptr<cv::ViewDatabase>& db)
    {
        if (path.empty() || !cv::utils::fs::exists(path))
            return false;
        const cv::String parameters = db->getIndexParameters();
        try
        {
            cv::FileStorage fs(path, cv::FileStorage::READ);
            db->read(fs["database"]);
        }
        catch (const cv::Exception& e)
        {
            std::cerr << "the cached index " << path << " does not read (" << e.what() << "); training again"
                      << std::endl;
            return false;
        }
        db->setIndexParameters(parameters);
        return true;
    }

    //! Writes `db`, just trained apart (trainIndex()), to `path` (from trainedIndexPath()).
    static void writeTrainedIndex(const std::string& path, const cv::Ptr<cv::ViewDatabase>& db)
    {
        if (path.empty())
            return;
        const std::string partial = path + ".partial.yml";
        {
            cv::FileStorage fs(partial, cv::FileStorage::WRITE);
            fs << "database" << "{";
            db->write(fs);
            fs << "}";
        }
        if (std::rename(partial.c_str(), path.c_str()) != 0)
            CV_Error(cv::Error::StsError, "cannot write " + path);
    }

private:
    static uint64_t fnv1a(const uchar* p, size_t n, uint64_t h = 14695981039346656037ull)
    {
        for (size_t i = 0; i < n; i++)
            h = (h ^ p[i]) * 1099511628211ull;
        return h;
    }

    std::string cachePath(const std::vector<uchar>& bytes) const
    {
        const uint64_t h = fnv1a((const uchar*)settings_.data(), settings_.size(), fnv1a(bytes.data(), bytes.size()));
        char name[32];
        std::snprintf(name, sizeof(name), "%016llx.features", (unsigned long long)h);
        return joinPath(folder_, name);
    }

    // The file: magic, image width and height, keypoint count, the KeyPoints as bytes, the
    // descriptors' rows, columns, type and stored type, their bytes. Float descriptors whose
    // values are all integers in [0, 255] (OpenCV's SIFT) are stored as bytes, a quarter the size.
    static std::string magic() { return "recog3d features 1\n"; }

    static bool read(const std::string& file, std::vector<cv::KeyPoint>& keypoints, cv::Mat& descriptors,
                     cv::Size& size)
    {
        std::ifstream in(file, std::ios::binary);
        std::string start(magic().size(), '\0');
        int32_t head[3], shape[4];
        if (!in.read(&start[0], (std::streamsize)start.size()) || start != magic() ||
            !in.read((char*)head, sizeof(head)) || head[2] < 0 || head[2] > (1 << 24))
            return false;
        keypoints.resize((size_t)head[2]);
        if (!in.read((char*)keypoints.data(), (std::streamsize)(keypoints.size() * sizeof(cv::KeyPoint))) ||
            !in.read((char*)shape, sizeof(shape)) || shape[0] != head[2] || shape[1] < 0 || shape[1] > (1 << 16) ||
            (shape[3] != CV_8U && shape[3] != CV_32F) || (shape[2] != CV_8U && shape[2] != CV_32F))
            return false;
        cv::Mat stored(shape[0], shape[1], shape[3]);  // convertTo() of an empty Mat would drop the type
        descriptors.create(shape[0], shape[1], shape[2]);
        if (!in.read((char*)stored.data, (std::streamsize)(stored.total() * stored.elemSize())) ||
            in.peek() != std::char_traits<char>::eof())
            return false;
        if (!stored.empty())
            stored.convertTo(descriptors, shape[2]);
        size = cv::Size(head[0], head[1]);
        return true;
    }

    //! Written to a temporary file renamed into place, so that a reader never sees a partial one.
    static void write(const std::string& file, const std::vector<cv::KeyPoint>& keypoints, const cv::Mat& descriptors,
                      const cv::Size& size)
    {
        cv::Mat stored = descriptors.isContinuous() ? descriptors : descriptors.clone();
        if (stored.type() == CV_32F && !stored.empty())
        {
            cv::Mat bytes;
            stored.convertTo(bytes, CV_8U);
            cv::Mat back;
            bytes.convertTo(back, CV_32F);
            if (cv::norm(back, stored, cv::NORM_INF) == 0)
                stored = bytes;
        }
        if (stored.type() != CV_8U && stored.type() != CV_32F)
            return;  // not cached: read() takes these two types only
        const int32_t head[3] = { size.width, size.height, (int32_t)keypoints.size() };
        const int32_t shape[4] = { stored.rows, stored.cols, descriptors.type(), stored.type() };
        const std::string partial = file + ".partial" + std::to_string((unsigned long long)(uintptr_t)&keypoints);
        std::ofstream out(partial, std::ios::binary);
        out << magic();
        out.write((const char*)head, sizeof(head));
        out.write((const char*)keypoints.data(), (std::streamsize)(keypoints.size() * sizeof(cv::KeyPoint)));
        out.write((const char*)shape, sizeof(shape));
        out.write((const char*)stored.data, (std::streamsize)(stored.total() * stored.elemSize()));
        closeWritten(out, partial);
        if (std::rename(partial.c_str(), file.c_str()) != 0)
            CV_Error(cv::Error::StsError, "cannot write " + file);
    }

    std::string folder_, settings_;
    std::atomic<int> hits_{ 0 };
};

} // namespace recog3d_samples

#endif
