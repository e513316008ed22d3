// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// The nearest-neighbour engines behind ViewDatabase. Rows are numbered 0, 1, ... in
// the order they were added; the database maps a row back to its view. The rest of
// the module sees this interface, never an engine's types.
#ifndef OPENCV_RECOG3D_DESCRIPTOR_INDEX_HPP
#define OPENCV_RECOG3D_DESCRIPTOR_INDEX_HPP

#include "precomp.hpp"

#include <memory>
#include <mutex>
#include <shared_mutex>

namespace cv {
namespace recog3d {

class DescriptorIndex
{
public:
    virtual ~DescriptorIndex() {}
    //! Whether add() works after the index was built (else the database rebuilds it).
    virtual bool canAdd() const = 0;
    //! Appends rows of the index's type and width.
    virtual void add(const Mat& rows) = 0;
    //! Gives back the spare capacity that add() leaves in storage that grows (FAISS's inverted lists).
    virtual void trim() {}
    /** The k nearest rows of each query row: indices CV_32S (-1 where there are fewer) and
    distances CV_32F (L2, not squared, for float descriptors; Hamming for binary ones), both
    query.rows x k. Const and safe to call from several threads at once. */
    virtual void search(const Mat& query, int k, Mat& indices, Mat& distances) const = 0;
    virtual int rows() const = 0;
    //! The engine as built: a FAISS factory string with its list count; empty for the kd-tree.
    virtual String description() const = 0;
    //! Rows [begin, end) as stored: exact for flat storage, decoded for compressed codes.
    virtual Mat reconstruct(int begin, int end) const = 0;
    /** The engine's own serialisation: a FAISS index whole, the kd-tree's trees without the
    descriptors they index (empty: the engine is rebuilt from the views instead). */
    virtual std::vector<uchar> serialize() const = 0;
    //! Whether the index's lists are memory-mapped from a file (mapFaissIndex()), not held in memory.
    virtual bool mapped() const { return false; }
};

/** Calls `search(begin, end)` on blocks of 32 of the rows [0, rows) under cv::parallel_for_
(cv::setNumThreads() applies). Each engine searches a row on its own, so the neighbours do not
depend on the thread count. */
template <typename F> void forRowBlocks(int rows, const F& search)
{
    const int blockRows = 32;
    parallel_for_(Range(0, (rows + blockRows - 1) / blockRows), [&](const Range& range) {
        search(range.start * blockRows, std::min(rows, range.end * blockRows));
    });
}

/** The default engine for float descriptors: 4 randomised kd-trees over `data` (CV_32F, kept
by reference, not copied), searched with 64 checks, as FlannBasedMatcher(KDTreeIndexParams(4),
SearchParams(64)) would, built with a fixed seed, or read from `trees` (the bytes of its
serialize() over the same `data`; throws when they are not trees over data of this size). It
cannot grow: the database rebuilds it. */
std::unique_ptr<DescriptorIndex> createKdTreeIndex(const Mat& data,
                                                   const std::vector<uchar>& trees = std::vector<uchar>());

//! Whether this build has the FAISS engine (CMake option RECOG3D_WITH_FAISS, libfaiss-dev).
bool haveFaiss();

/** A FAISS index over descriptors of `type` (CV_32F: faiss::index_factory, L2; CV_8U:
faiss::index_binary_factory, Hamming) and `cols` columns, from a factory `description`
such as "Flat", "HNSW32" or "IVF1024,SQ8" ("BFlat", "BHNSW32" for binary descriptors),
trained on `sample` (every row the index will hold) when the index needs training, then given `searchParameters`
(faiss::ParameterSpace syntax, "efSearch=64,nprobe=16"; empty: FAISS's defaults). Throws
cv::Exception for an unknown description or parameter, a sample too small to train on,
or a build without FAISS. An inverted file given without its list count ("IVF_HNSW32,PQ32")
takes the power of two nearest 4 sqrt(sample.rows), at most sample.rows / 39. */
std::unique_ptr<DescriptorIndex> createFaissIndex(const String& description, const String& searchParameters,
                                                  int type, int cols, const Mat& sample);

//! An index written by DescriptorIndex::serialize() from `description`; throws when the bytes are
//! not a FAISS index of `type` and `cols`.
std::unique_ptr<DescriptorIndex> readFaissIndex(std::vector<uchar> bytes, const String& description,
                                                const String& searchParameters, int type, int cols);

/** The rows of the index that readFaissIndex() would read from `bytes`, without the tables that
only its search needs (an IVF-PQ index's precomputed distance tables, nlist x 256 floats per
code byte: 268 MB for IVF8192,PQ32). */
int faissIndexRows(const std::vector<uchar>& bytes, int type, int cols);

/** readFaissIndex() of the index that fills the file `path` from byte `offset` to its end, with
an inverted file's lists memory-mapped read-only (faiss::IO_FLAG_MMAP) rather than read: they
are neither read nor checked until searched. The first add() copies them into memory; serialize()
gives the bytes they were read from. Other indexes are read whole. Throws as readFaissIndex(),
and when the file holds more than the index. */
std::unique_ptr<DescriptorIndex> mapFaissIndex(const String& path, size_t offset, const String& description,
                                               const String& searchParameters, int type, int cols);

/** ViewDatabase::write(), with the views' keypoints and descriptors and the kd-tree's trees or a
FAISS index in the data file `dataPath` instead of inside `fs` (when that is not empty); the
model names that file `dataName`. */
void writeDatabase(const ViewDatabase& db, FileStorage& fs, const String& dataPath, const String& dataName);

/** A readers-writer lock that lets a waiting writer in. std::shared_mutex (glibc's rwlock)
lets readers in while a writer waits, so queries that follow each other without a pause kept
an addView() waiting for as long as they went on. Here a reader passes a turnstile that a
writer holds while it waits: the readers already in finish, the next ones wait for the writer.
Not recursive: a thread that holds it must not take it again. */
class ViewsMutex
{
public:
    void lock()
    {
        std::lock_guard<std::mutex> gate(turnstile_);
        shared_.lock();
    }
    void unlock() { shared_.unlock(); }
    void lock_shared()
    {
        {
            std::lock_guard<std::mutex> gate(turnstile_);
        }
        shared_.lock_shared();
    }
    void unlock_shared() { shared_.unlock_shared(); }

private:
    std::mutex turnstile_;
    std::shared_mutex shared_;
};

/** A shared lock of the database for one query of HoughRecognizer (an empty lock for a
database of another class): adding, removing or training views, clear() and read() wait
until it is released, and under it the views and the index stay as they are. Call
matchLocked() under it, not match(), which would lock again. */
std::shared_lock<ViewsMutex> lockForQuery(const ViewDatabase& db);
void matchLocked(const ViewDatabase& db, InputArray queryDescriptors, std::vector<DMatch>& matches);

/** ViewDatabase::read(), with the name of a data file resolved against `modelDir` ("" or a
folder ending in a separator), and with `mapIndex` a FAISS index in the data file mapped
(HoughRecognizer::load()). */
void readDatabase(ViewDatabase& db, const FileNode& fn, const String& modelDir, bool mapIndex);

} // namespace recog3d
} // namespace cv

#endif
