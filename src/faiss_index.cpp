// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// The FAISS engine behind ViewDatabase: any index that faiss::index_factory (float
// descriptors, L2) or faiss::index_binary_factory (binary descriptors, Hamming) builds,
// serialised in FAISS's own format. FAISS exceptions become cv::Exception here, so the
// rest of the module never sees FAISS's types.
#include "precomp.hpp"
#include "descriptor_index.hpp"

#ifdef HAVE_FAISS
#include <faiss/AutoTune.h>
#include <faiss/IVFlib.h>
#include <faiss/IndexBinary.h>
#include <faiss/IndexBinaryHNSW.h>
#include <faiss/IndexBinaryIVF.h>
#include <faiss/IndexFlat.h>
#include <faiss/IndexHNSW.h>
#include <faiss/IndexIVF.h>
#include <faiss/IndexPreTransform.h>
#include <faiss/impl/FaissException.h>
#include <faiss/impl/io.h>
#include <faiss/index_factory.h>
#include <faiss/index_io.h>
#include <faiss/invlists/InvertedLists.h>
#include <faiss/invlists/OnDiskInvertedLists.h>
#ifdef _OPENMP
#include <omp.h>
#endif
#endif

#include <opencv2/core/hal/hal.hpp>

#include <cctype>
#include <cstdio>
#include <sstream>
#include <typeinfo>

namespace cv {
namespace recog3d {

#ifdef HAVE_FAISS
namespace {

template <typename F> auto callFaiss(const char* what, F f) -> decltype(f())
{
    try
    {
        return f();
    }
    catch (const faiss::FaissException& e)
    {
        CV_Error_(Error::StsBadArg, ("ViewDatabase: FAISS %s failed: %s", what, e.what()));
    }
    catch (const std::bad_alloc&)
    {
        CV_Error_(Error::StsNoMem, ("ViewDatabase: FAISS %s ran out of memory", what));
    }
}

//! "key=value,key=value" for the binary indexes, which faiss::ParameterSpace does not cover.
void setBinaryParameters(faiss::IndexBinary* index, const String& parameters)
{
    std::stringstream list(parameters);
    std::string item;
    while (std::getline(list, item, ','))
    {
        const size_t eq = item.find('=');
        const std::string key = item.substr(0, eq);
        const int value = eq == std::string::npos ? -1 : std::atoi(item.c_str() + eq + 1);
        CV_Check(value, value > 0, "ViewDatabase: binary index parameters are efSearch=N or nprobe=N, N > 0");
        if (faiss::IndexBinaryHNSW* hnsw = dynamic_cast<faiss::IndexBinaryHNSW*>(index))
            if (key == "efSearch")
            {
                hnsw->hnsw.efSearch = value;
                continue;
            }
        if (faiss::IndexBinaryIVF* ivf = dynamic_cast<faiss::IndexBinaryIVF*>(index))
            if (key == "nprobe")
            {
                ivf->nprobe = (size_t)value;
                continue;
            }
        CV_Error_(Error::StsBadArg, ("ViewDatabase: the binary index has no parameter '%s'", key.c_str()));
    }
}

/** An IndexFlatL2 whose distances to one vector are OpenCV's (cv::hal::normL2Sqr_, SIMD), where
FAISS's own are its scalar fallback in a build for the x86-64 baseline, such as Debian's: 49 ns
against 10 ns a 128-float distance, and in a search of an `IVF32768_HNSW32,PQ32np` among 10^4
views, 22% of the time went to it (doc/notes.md). Those distances are the ones an HNSW graph
over it computes, so this serves as the graph's storage. It is written as the IndexFlatL2 it is. */
struct OpenCVFlatL2 CV_FINAL : faiss::IndexFlatL2
{
    explicit OpenCVFlatL2(faiss::IndexFlat& from) : faiss::IndexFlatL2(from.d)
    {
        codes.swap(from.codes);
        ntotal = from.ntotal;
    }

    struct Distances CV_FINAL : faiss::FlatCodesDistanceComputer
    {
        Distances(const float* rows, int d) : FlatCodesDistanceComputer((const uint8_t*)rows, d * sizeof(float)), d_(d)
        {
        }
        void set_query(const float* x) CV_OVERRIDE { query_ = x; }
        float distance_to_code(const uint8_t* code) CV_OVERRIDE
        {
            return hal::normL2Sqr_(query_, (const float*)code, d_);
        }
        float symmetric_dis(idx_t i, idx_t j) CV_OVERRIDE
        {
            const float* rows = (const float*)codes;
            return hal::normL2Sqr_(rows + i * d_, rows + j * d_, d_);
        }

    private:
        const float* query_ = nullptr;
        int d_;
    };

    faiss::FlatCodesDistanceComputer* get_FlatCodesDistanceComputer() const CV_OVERRIDE
    {
        return new Distances(get_xb(), (int)d);
    }
};

/** Gives the HNSW graph of `index` (the index itself, under a pre-transform or not, or an inverted
file's quantiser) OpenCVFlatL2 storage; other indexes are left as they are. */
void useOpenCVDistances(faiss::Index* index)
{
    if (faiss::IndexIVF* ivf = faiss::ivflib::try_extract_index_ivf(index))
        index = ivf->quantizer;
    else if (faiss::IndexPreTransform* transformed = dynamic_cast<faiss::IndexPreTransform*>(index))
        index = transformed->index;
    faiss::IndexHNSW* hnsw = dynamic_cast<faiss::IndexHNSW*>(index);
    // The factory's graph stores an IndexFlat, one read back an IndexFlatL2.
    if (!hnsw || !hnsw->own_fields || !hnsw->storage || hnsw->storage->metric_type != faiss::METRIC_L2 ||
        (typeid(*hnsw->storage) != typeid(faiss::IndexFlat) && typeid(*hnsw->storage) != typeid(faiss::IndexFlatL2)))
        return;
    faiss::IndexFlat* flat = static_cast<faiss::IndexFlat*>(hnsw->storage);
    hnsw->storage = new OpenCVFlatL2(*flat);
    delete flat;
}

/** Where `description` names an inverted file without its list count ("IVF,PQ32", "IVF_HNSW32,PQ32",
"BIVF"), the position just after that "IVF"; npos when it names none. */
size_t openListCount(const String& description)
{
    for (size_t at = description.find("IVF"); at != String::npos; at = description.find("IVF", at + 1))
    {
        const size_t start = at > 0 && description[at - 1] == 'B' ? at - 1 : at;
        const size_t end = at + 3;
        const bool counted = end < description.size() && std::isdigit((uchar)description[end]);
        if ((start == 0 || description[start - 1] == ',') && !counted)
            return end;
    }
    return String::npos;
}

/** The list count of an inverted file over `rows` descriptors: the power of two nearest
4 sqrt(rows), the low end of the 4-16 sqrt(N) of FAISS's guide (more lists train more slowly),
halved until each list has FAISS's minimum of 39 training points, and at least 1. */
int listCountFor(int64 rows)
{
    int lists = 1 << cvRound(std::log2(std::max(1., 4 * std::sqrt((double)rows))));
    while (lists > 1 && (int64)lists * 39 > rows)
        lists /= 2;
    return lists;
}

//! `description` with `lists` as the count of an inverted file that names none.
String withListCount(const String& description, int lists)
{
    const size_t at = openListCount(description);
    if (at == String::npos)
        return description;
    return description.substr(0, at) + std::to_string(lists) + description.substr(at);
}

class FaissIndex CV_FINAL : public DescriptorIndex
{
public:
    /** `description` is the factory string asked for; an inverted file it names without a count
    is described with the count of the index given. */
    FaissIndex(faiss::Index* floats, faiss::IndexBinary* binary, const String& description,
               const String& searchParameters, int cols, size_t mappedFrom = 0)
        : floats_(floats), binary_(binary), cols_(cols), mappedFrom_(mappedFrom)
    {
        if (floats_)
            useOpenCVDistances(floats_.get());
        description_ = withListCount(description, invertedLists() ? (int)invertedLists()->nlist : 0);
        // A mapped index's pages come in as the search touches them; FAISS's prefetch would start
        // threads of its own at each search, beside the blocks of forRowBlocks().
        if (faiss::OnDiskInvertedLists* lists = mappedLists())
            lists->prefetch_nthread = 0;
        if (searchParameters.empty())
            return;
        if (floats_)
            callFaiss("search parameters", [&] {
                faiss::ParameterSpace().set_index_parameters(floats_.get(), searchParameters.c_str());
            });
        else
            setBinaryParameters(binary_.get(), searchParameters);
    }

    bool canAdd() const CV_OVERRIDE { return true; }

    /** An add that at least doubles the index (train()'s, of every view) then trims (trim()).
    A view added to a large index leaves it as it is, so adding stays amortised. */
    void add(const Mat& rowsIn) CV_OVERRIDE
    {
        const Mat rows = rowsIn.isContinuous() ? rowsIn : rowsIn.clone();
        const bool doubles = rows.rows >= this->rows();
        unmap();
        callFaiss("add", [&] {
            if (floats_)
                floats_->add(rows.rows, rows.ptr<float>());
            else
                binary_->add(rows.rows, rows.ptr<uchar>());
        });
        if (doubles)
            trim();
    }

    /** An inverted file's lists grow one entry at a time and so hold up to twice their entries:
    trimmed, IVF256_HNSW32,PQ32 holds 69 bytes per keypoint added, not 88 (doc/notes.md). */
    void trim() CV_OVERRIDE
    {
        faiss::ArrayInvertedLists* lists = dynamic_cast<faiss::ArrayInvertedLists*>(invertedLists());
        for (size_t list = 0; lists && list < lists->nlist; list++)
        {
            lists->codes[list].shrink_to_fit();
            lists->ids[list].shrink_to_fit();
        }
    }

    /** In blocks of rows (forRowBlocks()), each block by FAISS on one OpenMP thread:
    cv::setNumThreads() applies as for the kd-tree, and several callers (the database is searched
    from several threads at once) do not each start a team of FAISS's OpenMP threads. */
    void search(const Mat& queryIn, int k, Mat& indices, Mat& distances) const CV_OVERRIDE
    {
        const Mat query = queryIn.isContinuous() ? queryIn : queryIn.clone();
        distances.create(query.rows, k, CV_32F);
        indices.create(query.rows, k, CV_32S);
        forRowBlocks(query.rows, [&](int begin, int end) {
            OneOpenMPThread one;
            searchRows(query.rowRange(begin, end), k, indices.rowRange(begin, end), distances.rowRange(begin, end));
        });
    }

    int rows() const CV_OVERRIDE { return (int)(floats_ ? floats_->ntotal : binary_->ntotal); }
    String description() const CV_OVERRIDE { return description_; }

    Mat reconstruct(int begin, int end) const CV_OVERRIDE
    {
        Mat rows(end - begin, cols_, floats_ ? CV_32F : CV_8U);
        if (rows.empty())
            return rows;
        callFaiss("reconstruct", [&] {
            if (floats_)
                floats_->reconstruct_n(begin, end - begin, rows.ptr<float>());
            else  // row by row: FAISS 1.7.3's IndexBinary::reconstruct_n steps by bits, not bytes
                for (int row = begin; row < end; row++)
                    binary_->reconstruct(row, rows.ptr<uchar>(row - begin));
        });
        return rows;
    }

    bool mapped() const CV_OVERRIDE { return mappedLists() != nullptr; }

    /** A mapped index is as read (add() copies it into memory first): the bytes it was read
    from, which the mapping holds from `mappedFrom_` to the end of its file. */
    std::vector<uchar> serialize() const CV_OVERRIDE
    {
        if (const faiss::OnDiskInvertedLists* lists = mappedLists())
            return std::vector<uchar>(lists->ptr + mappedFrom_, lists->ptr + lists->totsize);
        faiss::VectorIOWriter writer;
        callFaiss("write", [&] {
            if (floats_)
                faiss::write_index(floats_.get(), &writer);
            else
                faiss::write_index_binary(binary_.get(), &writer);
        });
        return std::move(writer.data);
    }

private:
    //! The lists of an inverted file (float or binary, under any pre-transform); null for other indexes.
    faiss::InvertedLists* invertedLists() const
    {
        if (floats_)
        {
            faiss::IndexIVF* ivf = faiss::ivflib::try_extract_index_ivf(floats_.get());
            return ivf ? ivf->invlists : nullptr;
        }
        faiss::IndexBinaryIVF* ivf = dynamic_cast<faiss::IndexBinaryIVF*>(binary_.get());
        return ivf ? ivf->invlists : nullptr;
    }

    //! The lists of an inverted file read with IO_FLAG_MMAP (mapIndex()); null for an index in memory.
    faiss::OnDiskInvertedLists* mappedLists() const
    {
        return dynamic_cast<faiss::OnDiskInvertedLists*>(invertedLists());
    }

    //! Replaces mapped lists (read-only) by a copy of them in memory, which add() can grow.
    void unmap()
    {
        const faiss::OnDiskInvertedLists* lists = mappedLists();
        if (!lists)
            return;
        std::unique_ptr<faiss::ArrayInvertedLists> copy(new faiss::ArrayInvertedLists(lists->nlist, lists->code_size));
        callFaiss("copying the mapped lists", [&] {
            for (size_t list = 0; list < lists->nlist; list++)
                copy->add_entries(list, lists->list_size(list), lists->get_ids(list), lists->get_codes(list));
        });
        if (floats_)
            faiss::ivflib::try_extract_index_ivf(floats_.get())->replace_invlists(copy.release(), true);
        else
            dynamic_cast<faiss::IndexBinaryIVF*>(binary_.get())->replace_invlists(copy.release(), true);
    }

    //! Limits the OpenMP regions this thread starts to one thread, while it lives.
    struct OneOpenMPThread
    {
#ifdef _OPENMP
        const int saved = omp_get_max_threads();
        OneOpenMPThread() { omp_set_num_threads(1); }
        ~OneOpenMPThread() { omp_set_num_threads(saved); }
#endif
    };

    void searchRows(const Mat& query, int k, Mat indices, Mat distances) const
    {
        std::vector<faiss::Index::idx_t> labels((size_t)query.rows * k);
        if (floats_)
        {
            callFaiss("search", [&] {
                floats_->search(query.rows, query.ptr<float>(), k, distances.ptr<float>(), labels.data());
            });
            for (int i = 0; i < distances.rows; i++)
                for (float* d = distances.ptr<float>(i), *end = d + k; d != end; ++d)
                    *d = std::sqrt(std::max(*d, 0.f));  // squared L2; FAISS's BLAS path can go just below 0
        }
        else
        {
            Mat hamming(query.rows, k, CV_32S);
            callFaiss("search", [&] {
                binary_->search(query.rows, query.ptr<uchar>(), k, hamming.ptr<int32_t>(), labels.data());
            });
            hamming.convertTo(distances, CV_32F);
        }
        const faiss::Index::idx_t total = rows();
        for (int i = 0; i < indices.rows; i++)
            for (int j = 0; j < k; j++)
            {
                const faiss::Index::idx_t row = labels[(size_t)i * k + j];
                if (row < -1 || row >= total)  // a mapped index's lists are not checksummed
                    CV_Error_(Error::StsError, ("ViewDatabase::match: the FAISS index gave row %lld of %lld (a damaged "
                                                "index)", (long long)row, (long long)total));
                indices.at<int>(i, j) = (int)row;
            }
    }

    std::unique_ptr<faiss::Index> floats_;
    std::unique_ptr<faiss::IndexBinary> binary_;
    String description_;  // the factory string it was built from, with its list count
    int cols_;
    size_t mappedFrom_;   // mapped: where the index starts in its file
};

void checkType(int type)
{
    CV_Check(type, type == CV_32F || type == CV_8U, "ViewDatabase: FAISS indexes take CV_32F or CV_8U descriptors");
}

//! Throws unless an index read from a model has the views' width: `cols` floats, or `cols` bytes of a binary index.
void checkDimensions(int dims, int cols, bool binary)
{
    const int expected = binary ? cols * 8 : cols;
    if (dims != expected)
        CV_Error_(Error::StsParseError, ("ViewDatabase: the stored FAISS index has %d %s, the views %d", dims,
                                         binary ? "bits" : "dimensions", expected));
}

} // namespace

bool haveFaiss()
{
    return true;
}

std::unique_ptr<DescriptorIndex> createFaissIndex(const String& descriptionIn, const String& searchParameters,
                                                  int type, int cols, const Mat& sampleIn)
{
    checkType(type);
    const Mat sample = sampleIn.isContinuous() ? sampleIn : sampleIn.clone();
    const String description = withListCount(descriptionIn, listCountFor(sample.rows));
    if (type == CV_32F)
    {
        std::unique_ptr<faiss::Index> index(
            callFaiss("index_factory", [&] { return faiss::index_factory(cols, description.c_str()); }));
        useOpenCVDistances(index.get());  // before training, which searches the quantiser too
        if (!index->is_trained)
            callFaiss("training", [&] { index->train(sample.rows, sample.ptr<float>()); });
        return std::unique_ptr<DescriptorIndex>(
            new FaissIndex(index.release(), 0, description, searchParameters, cols));
    }
    std::unique_ptr<faiss::IndexBinary> index(
        callFaiss("index_binary_factory", [&] { return faiss::index_binary_factory(cols * 8, description.c_str()); }));
    if (!index->is_trained)
        callFaiss("training", [&] { index->train(sample.rows, sample.ptr<uchar>()); });
    return std::unique_ptr<DescriptorIndex>(new FaissIndex(0, index.release(), description, searchParameters, cols));
}

namespace {

std::unique_ptr<DescriptorIndex> readFaissIndex(std::vector<uchar> bytes, const String& description,
                                                const String& searchParameters, int type, int cols, int flags)
{
    checkType(type);
    faiss::VectorIOReader reader;
    reader.data.swap(bytes);
    if (type == CV_32F)
    {
        std::unique_ptr<faiss::Index> index(callFaiss("read", [&] { return faiss::read_index(&reader, flags); }));
        checkDimensions((int)index->d, cols, false);
        return std::unique_ptr<DescriptorIndex>(
            new FaissIndex(index.release(), 0, description, searchParameters, cols));
    }
    std::unique_ptr<faiss::IndexBinary> index(
        callFaiss("read", [&] { return faiss::read_index_binary(&reader, flags); }));
    checkDimensions((int)index->d, cols, true);
    return std::unique_ptr<DescriptorIndex>(new FaissIndex(0, index.release(), description, searchParameters, cols));
}

} // namespace

std::unique_ptr<DescriptorIndex> readFaissIndex(std::vector<uchar> bytes, const String& description,
                                                const String& searchParameters, int type, int cols)
{
    return readFaissIndex(std::move(bytes), description, searchParameters, type, cols, 0);
}

int faissIndexRows(const std::vector<uchar>& bytes, int type, int cols)
{
    return readFaissIndex(bytes, String(), String(), type, cols, faiss::IO_FLAG_SKIP_PRECOMPUTE_TABLE)->rows();
}

std::unique_ptr<DescriptorIndex> mapFaissIndex(const String& path, size_t offset, const String& description,
                                               const String& searchParameters, int type, int cols)
{
    checkType(type);
    std::unique_ptr<FILE, int (*)(FILE*)> file(std::fopen(path.c_str(), "rb"), std::fclose);
    if (!file || std::fseek(file.get(), (long)offset, SEEK_SET) != 0)
        CV_Error_(Error::StsParseError, ("ViewDatabase: cannot open %s to map its index", path.c_str()));
    faiss::FileIOReader reader(file.get());
    reader.name = path;
    std::unique_ptr<faiss::Index> floats;
    std::unique_ptr<faiss::IndexBinary> binary;
    if (type == CV_32F)
        floats.reset(callFaiss("read", [&] { return faiss::read_index(&reader, faiss::IO_FLAG_MMAP); }));
    else
        binary.reset(callFaiss("read", [&] { return faiss::read_index_binary(&reader, faiss::IO_FLAG_MMAP); }));
    const long end = std::ftell(file.get());
    if (std::fseek(file.get(), 0, SEEK_END) != 0 || std::ftell(file.get()) != end)
        CV_Error_(Error::StsParseError, ("ViewDatabase: %s holds more than its index", path.c_str()));
    checkDimensions((int)(floats ? floats->d : binary->d), cols, !floats);
    return std::unique_ptr<DescriptorIndex>(
        new FaissIndex(floats.release(), binary.release(), description, searchParameters, cols, offset));
}

#else

bool haveFaiss()
{
    return false;
}

std::unique_ptr<DescriptorIndex> createFaissIndex(const String&, const String&, int, int, const Mat&)
{
    CV_Error(Error::StsNotImplemented, "ViewDatabase: this build has no FAISS (libfaiss-dev, RECOG3D_WITH_FAISS)");
}

std::unique_ptr<DescriptorIndex> readFaissIndex(std::vector<uchar>, const String&, const String&, int, int)
{
    CV_Error(Error::StsNotImplemented, "ViewDatabase: the model holds a FAISS index and this build has no FAISS "
                                       "(libfaiss-dev, RECOG3D_WITH_FAISS)");
}

int faissIndexRows(const std::vector<uchar>&, int, int)
{
    CV_Error(Error::StsNotImplemented, "ViewDatabase: the model holds a FAISS index and this build has no FAISS "
                                       "(libfaiss-dev, RECOG3D_WITH_FAISS)");
}

std::unique_ptr<DescriptorIndex> mapFaissIndex(const String&, size_t, const String&, const String&, int, int)
{
    CV_Error(Error::StsNotImplemented, "ViewDatabase: the model holds a FAISS index and this build has no FAISS "
                                       "(libfaiss-dev, RECOG3D_WITH_FAISS)");
}

#endif

} // namespace recog3d
} // namespace cv
