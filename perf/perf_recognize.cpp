// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Recognize/<stage>/<views>: one 640x480 query against databases of 10, 100 and
// 1000 training views (seeded synthetic textures, 320x240, SIFT). The query holds
// view 0 under a 40-degree perspective warp in clutter. Stages, timed apart on the
// same data: extract (SIFT on the query), match (kNN + ratio test against the
// database; its kd-tree search runs on OpenCV's threads) and match_1thread (the same
// under cv::setNumThreads(1)), match_flann (the same views and ratio test behind
// FlannBasedMatcher with the same kd-tree parameters, which searches on one thread;
// counters: its matches kept and its heap per view), vote (Hough), and vote+verify_<method>
// (recognizeMatches, which votes and verifies; combined is the default method). Counters: detections; per training view, the raw size of its
// descriptors (128 floats per keypoint) and the heap the database really holds after
// train() (keypoints, descriptors, FLANN index: glibc's mallinfo2 before and after
// building it), and their ratio; the query's keypoint and match counts.
#include <benchmark/benchmark.h>

#include "../test/test_synthetic.hpp"

#include <fstream>
#include <map>
#include <memory>
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
#include <malloc.h>
#define RECOG3D_PERF_HEAP 1
#endif

namespace {

using namespace opencv_test::recog3d_test;

struct Setup
{
    Ptr<HoughRecognizer> rec;
    Mat query;
    std::vector<KeyPoint> kps;
    Mat desc;
    std::vector<DMatch> matches;
    double descriptorBytesPerView = 0;
    double heapBytesPerView = -1;  // -1: not measurable here
    // The same views behind FlannBasedMatcher(KDTreeIndexParams(4), SearchParams(64)), the
    // kd-tree the database builds itself, and what it holds and keeps.
    Ptr<ViewDatabase> flannDb;
    double flannHeapBytesPerView = -1;
    size_t flannMatches = 0;
};

//! Bytes allocated on the heap (in use), or -1 where mallinfo2 is missing.
double heapInUse()
{
#ifdef RECOG3D_PERF_HEAP
    const struct mallinfo2 mi = mallinfo2();
    return (double)(mi.uordblks + mi.hblkhd);
#else
    return -1;
#endif
}

const Setup& setup(int views)
{
    static std::map<int, std::unique_ptr<Setup> > cache;
    std::unique_ptr<Setup>& s = cache[views];
    if (s)
        return *s;
    s.reset(new Setup);
    const double heapBefore = heapInUse();
    s->rec = HoughRecognizer::create();
    const Size viewSize(320, 240);
    size_t descriptorBytes = 0;
    for (int v = 0; v < views; v++)
    {
        s->rec->addView(texturedImage(viewSize, 5000 + v), "view" + std::to_string(v));
        descriptorBytes += s->rec->getDatabase()->viewKeypoints()[v].size() * 128 * sizeof(float);
    }
    s->rec->train();
    s->descriptorBytesPerView = (double)descriptorBytes / views;
    if (heapBefore >= 0)
        s->heapBytesPerView = (heapInUse() - heapBefore) / views;
    // The query: view 0 warped by a perspective homography into a textured background.
    const Matx33d H = Matx33d(1, 0, 160, 0, 1, 120, 0, 0, 1) * orbitPlaneHomography(40., 10., 500., viewSize);
    s->query = texturedImage(Size(640, 480), 99);
    Mat warped, mask;
    warpPerspective(texturedImage(viewSize, 5000), warped, Mat(H), s->query.size());
    warpPerspective(Mat(viewSize, CV_8U, Scalar(255)), mask, Mat(H), s->query.size(), INTER_NEAREST);
    warped.copyTo(s->query, mask);
    s->rec->getDatabase()->detectAndCompute(s->query, s->kps, s->desc);
    s->rec->getDatabase()->match(s->desc, s->matches);

    const Ptr<ViewDatabase> db = s->rec->getDatabase();
    const double flannBefore = heapInUse();
    s->flannDb = ViewDatabase::create(Ptr<Feature2D>(), makePtr<FlannBasedMatcher>(makePtr<flann::KDTreeIndexParams>(4),
                                                                                    makePtr<flann::SearchParams>(64)),
                                      db->getRatio(), db->getKnn());
    for (int v = 0; v < views; v++)
        s->flannDb->addViewFeatures(db->getViewKeypoints(v), db->getViewDescriptors(v), db->getLabel(v),
                                    db->getViewSize(v));
    s->flannDb->train();
    // One search first: FlannBasedMatcher builds its index at the first knnMatch().
    std::vector<DMatch> flannMatches;
    s->flannDb->match(s->desc, flannMatches);
    s->flannMatches = flannMatches.size();
    if (flannBefore >= 0)
        s->flannHeapBytesPerView = (heapInUse() - flannBefore) / views;
    return *s;
}

enum Stage { EXTRACT, MATCH, MATCH_1THREAD, MATCH_FLANN, VOTE, VERIFY };

void Recognize(benchmark::State& state, Stage stage, int method)
{
    const Setup& s = setup((int)state.range(0));
    s.rec->setMethod(method);
    std::vector<KeyPoint> kps;
    Mat desc;
    std::vector<DMatch> matches;
    std::vector<HoughCluster> clusters;
    std::vector<Detection> dets;
    const std::vector<std::vector<KeyPoint> >& viewKps = s.rec->getDatabase()->viewKeypoints();
    const std::vector<Size>& viewSizes = s.rec->getDatabase()->viewSizes();
    const int threads = getNumThreads();
    if (stage == MATCH_1THREAD)
        setNumThreads(1);
    for (auto _ : state)
    {
        switch (stage)
        {
        case EXTRACT: s.rec->getDatabase()->detectAndCompute(s.query, kps, desc); break;
        case MATCH:
        case MATCH_1THREAD: s.rec->getDatabase()->match(s.desc, matches); break;
        case MATCH_FLANN: s.flannDb->match(s.desc, matches); break;
        case VOTE: s.rec->getHough()->cluster(s.kps, s.matches, viewKps, viewSizes, clusters); break;
        case VERIFY: s.rec->recognizeMatches(s.kps, s.matches, s.query.size(), dets); break;
        }
        benchmark::ClobberMemory();
    }
    setNumThreads(threads);
    if (stage == VERIFY)
        state.counters["detections"] = (double)dets.size();
    if (stage == VOTE)
        state.counters["clusters"] = (double)clusters.size();
    state.counters["descriptor_bytes_per_view"] = s.descriptorBytesPerView;
    if (s.heapBytesPerView >= 0)
    {
        state.counters["heap_bytes_per_view"] = s.heapBytesPerView;
        state.counters["heap_over_descriptors"] = s.heapBytesPerView / s.descriptorBytesPerView;
    }
    if (stage == MATCH_FLANN)
    {
        state.counters["matches_kept"] = (double)s.flannMatches;
        if (s.flannHeapBytesPerView >= 0)
            state.counters["flann_heap_bytes_per_view"] = s.flannHeapBytesPerView;
    }
    state.counters["query_keypoints"] = (double)s.kps.size();
    state.counters["matches"] = (double)s.matches.size();
}

/** Recognize/train[_distinctive]/<views>: ViewDatabase::train() on the same views (each its own
label) and features, without and with the training-side ratio test (distinctiveness 0.8, which
train() prepares with one kNN search of every training descriptor). Counters: the heap the
trained database holds per view, and the bytes per view of its saved model (YAML). */
void Train(benchmark::State& state, double distinctiveness)
{
    const Setup& s = setup((int)state.range(0));
    const Ptr<ViewDatabase> src = s.rec->getDatabase();
    const int views = src->getNumViews();
    const double heapBefore = heapInUse();
    Ptr<ViewDatabase> db = ViewDatabase::create();
    db->setDistinctiveness(distinctiveness);
    for (int v = 0; v < views; v++)
        db->addViewFeatures(src->getViewKeypoints(v), src->getViewDescriptors(v), src->getLabel(v),
                            src->getViewSize(v));
    for (auto _ : state)
    {
        db->train();
        benchmark::ClobberMemory();
    }
    if (heapBefore >= 0)
        state.counters["heap_bytes_per_view"] = (heapInUse() - heapBefore) / views;
    FileStorage fs(".yml", FileStorage::WRITE | FileStorage::MEMORY);
    fs << "db" << "{";
    db->write(fs);
    fs << "}";
    state.counters["model_bytes_per_view"] = (double)fs.releaseAndGetString().size() / views;
}

enum IndexOp { INDEX_TRAIN, INDEX_MATCH, INDEX_ADD_VIEW, INDEX_SAVE, INDEX_LOAD, INDEX_SAVE_FILE, INDEX_LOAD_FILE };

//! The views of setup(views), in a new recognizer whose database is on `engine` ("": the kd-tree).
Ptr<HoughRecognizer> copyOnEngine(int views, const String& engine)
{
    const Ptr<ViewDatabase> src = setup(views).rec->getDatabase();
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    const Ptr<ViewDatabase> db = rec->getDatabase();
    db->setIndex(engine);
    for (int v = 0; v < views; v++)
        db->addViewFeatures(src->getViewKeypoints(v), src->getViewDescriptors(v), src->getLabel(v),
                            src->getViewSize(v));
    return rec;
}

//! Bytes of the file at `path` (0: none).
double fileBytes(const String& path)
{
    std::ifstream f(path, std::ios::binary | std::ios::ate);
    return f ? (double)f.tellg() : 0.;
}

String savedDatabase(const ViewDatabase& db)
{
    FileStorage fs(".yml", FileStorage::WRITE | FileStorage::MEMORY);
    fs << "db" << "{";
    db.write(fs);
    fs << "}";
    return fs.releaseAndGetString();
}

/** Index/<op>/<engine>/<views>: the views and query of Recognize/ behind each index engine of
ViewDatabase (kdtree: the default; the others FAISS factory strings, FAISS's default search
parameters). Timed: train() (train), match() of the query (match), adding one view to the
trained database until it is searchable again (add_view, 10 views: the kd-tree is rebuilt each
time, FAISS grows in place), write() to an in-memory YAML model (save) and read() of it until
the database is trained (load), and the recognizer's HoughRecognizer::save() to a YAML file,
which puts the views' features, the kd-tree's trees or a FAISS index in a data file beside it
(save_file), and HoughRecognizer::load() of that (load_file). Counters: the heap the trained
database holds per view, the in-memory model's bytes per view (model_bytes_per_view; the
files': file_bytes_per_view), and the matches of the query (which recall changes). One trained
database per engine serves every op but add_view, which works on a copy read from its model. */
struct Indexed
{
    Ptr<HoughRecognizer> rec;
    Ptr<ViewDatabase> db;
    String model, modelPath;
    double heapBytesPerView = -1;
    ~Indexed()
    {
        if (modelPath.empty())
            return;
        std::vector<String> files;
        glob(modelPath + ".*.data", files, false);
        files.push_back(modelPath);
        for (const String& f : files)
            std::remove(f.c_str());
    }
};

const Indexed& indexed(int views, const String& engine)
{
    static std::map<std::pair<int, String>, std::unique_ptr<Indexed> > cache;
    std::unique_ptr<Indexed>& e = cache[std::make_pair(views, engine)];
    if (e)
        return *e;
    setup(views);
    e.reset(new Indexed);
    const double heapBefore = heapInUse();
    e->rec = copyOnEngine(views, engine);
    e->db = e->rec->getDatabase();
    e->db->train();
    if (heapBefore >= 0)
        e->heapBytesPerView = (heapInUse() - heapBefore) / views;
    e->model = savedDatabase(*e->db);
    e->modelPath = tempfile(".yml");
    e->rec->save(e->modelPath);
    return *e;
}

Ptr<ViewDatabase> readDatabase(const String& model)
{
    FileStorage fs(model, FileStorage::READ | FileStorage::MEMORY);
    Ptr<ViewDatabase> db = ViewDatabase::create();
    db->read(fs["db"]);
    if (!db->isTrained())
        db->train();
    return db;
}

void Index(benchmark::State& state, const String& engine, IndexOp op)
{
    const int views = (int)state.range(0);
    const Setup& s = setup(views);
    const Indexed& e = indexed(views, engine);
    const Ptr<ViewDatabase> src = s.rec->getDatabase();
    Ptr<ViewDatabase> db = op == INDEX_ADD_VIEW ? readDatabase(e.model) : e.db;
    std::vector<DMatch> matches;
    for (auto _ : state)
    {
        switch (op)
        {
        case INDEX_TRAIN: db->train(); break;
        case INDEX_MATCH: db->match(s.desc, matches); break;
        case INDEX_ADD_VIEW:
            db->addViewFeatures(src->getViewKeypoints(1), src->getViewDescriptors(1), "added", src->getViewSize(1));
            if (!db->isTrained())
                db->train();
            break;
        case INDEX_SAVE: benchmark::DoNotOptimize(savedDatabase(*db)); break;
        case INDEX_LOAD: benchmark::DoNotOptimize(readDatabase(e.model)); break;
        case INDEX_SAVE_FILE: e.rec->save(e.modelPath); break;
        case INDEX_LOAD_FILE: benchmark::DoNotOptimize(HoughRecognizer::load(e.modelPath)); break;
        }
        benchmark::ClobberMemory();
    }
    if (e.heapBytesPerView >= 0)
        state.counters["heap_bytes_per_view"] = e.heapBytesPerView;
    state.counters["model_bytes_per_view"] = (double)e.model.size() / views;
    std::vector<String> dataFile;
    glob(e.modelPath + ".*.data", dataFile, false);
    state.counters["file_bytes_per_view"] =
        (fileBytes(e.modelPath) + (dataFile.empty() ? 0. : fileBytes(dataFile[0]))) / views;
    e.db->match(s.desc, matches);
    state.counters["matches"] = (double)matches.size();
}

void registerAll()
{
    struct Entry
    {
        const char* name;
        Stage stage;
        int method;
    };
    const Entry entries[] = { { "extract", EXTRACT, RECOG3D_LOWE },
                              { "match", MATCH, RECOG3D_LOWE },
                              { "match_1thread", MATCH_1THREAD, RECOG3D_LOWE },
                              { "match_flann", MATCH_FLANN, RECOG3D_LOWE },
                              { "vote", VOTE, RECOG3D_LOWE },
                              { "vote+verify_lowe", VERIFY, RECOG3D_LOWE },
                              { "vote+verify_homography", VERIFY, RECOG3D_HOMOGRAPHY },
                              { "vote+verify_homography3d", VERIFY, RECOG3D_HOMOGRAPHY_3D },
                              { "vote+verify_combined", VERIFY, RECOG3D_COMBINED } };
    for (const Entry& e : entries)
        for (int views : { 10, 100, 1000 })
        {
            const Stage stage = e.stage;
            const int method = e.method;
            benchmark::RegisterBenchmark((std::string("Recognize/") + e.name).c_str(),
                                         [stage, method](benchmark::State& st) { Recognize(st, stage, method); })
                ->Arg(views)
                ->Unit(benchmark::kMillisecond);
        }
    struct IndexEntry
    {
        const char* name;
        IndexOp op;
    };
    const IndexEntry ops[] = { { "train", INDEX_TRAIN }, { "match", INDEX_MATCH }, { "add_view", INDEX_ADD_VIEW },
                               { "save", INDEX_SAVE }, { "load", INDEX_LOAD }, { "save_file", INDEX_SAVE_FILE },
                               { "load_file", INDEX_LOAD_FILE } };
    std::vector<String> engines = { "" };
    try
    {
        ViewDatabase::create()->setIndex("Flat");
        engines.insert(engines.end(), { "Flat", "HNSW32", "HNSW32,SQ8" });
    }
    catch (const cv::Exception&)  // a build without FAISS: the kd-tree alone
    {
    }
    for (const IndexEntry& e : ops)
        for (const String& engine : engines)
        {
            const IndexOp op = e.op;
            const String name = String("Index/") + e.name + "/" + (engine.empty() ? String("kdtree") : engine);
            benchmark::internal::Benchmark* b = benchmark::RegisterBenchmark(
                name.c_str(), [engine, op](benchmark::State& st) { Index(st, engine, op); });
            b->Arg(1000)->Unit(benchmark::kMillisecond);
            if (op == INDEX_ADD_VIEW)
                b->Iterations(10);
        }
    for (int views : { 10, 100 })
        for (double distinctiveness : { 0., 0.8 })
            benchmark::RegisterBenchmark(distinctiveness > 0 ? "Recognize/train_distinctive" : "Recognize/train",
                                         [distinctiveness](benchmark::State& st) { Train(st, distinctiveness); })
                ->Arg(views)
                ->Unit(benchmark::kMillisecond);
}

const bool registered = (registerAll(), true);

} // namespace
