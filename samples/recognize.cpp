// example_recog3d_recognize: train on views (or load a saved model), recognize objects in
// query images, print the detections, write annotated images and (optionally) JSON.
#include <opencv2/recog3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/core/utils/filesystem.hpp>

#include "sample_common.hpp"

#include <iostream>

namespace {

using namespace recog3d_samples;

const char* kKeys =
    "{help h usage ? |      | print this help }"
    "{json           |      | write the detections as JSON to this file }"
    "{out            |      | folder for annotated PNG images (created) }"
    "{method         | combined | combined (default), lowe, homography or homography3d (not with --model) }"
    "{save           |      | save the trained model to this file (.yml, .json, .xml, optionally .gz) }"
    "{model          |      | query this saved model instead of training: every image given is a query }"
    "{add            |      | with --model: add the views of this train.csv (image,label) or image to the model }"
    "{index          |      | index engine: a FAISS factory string (Flat, HNSW32, ...; a build with FAISS), "
    "empty: the default kd-tree; with --model the index is rebuilt }"
    "{@train         |      | train.csv (image,label) or one image (label = file stem) }"
    "{@queries       |      | query images (one or more) }";

//! What a detection's score says, in words.
std::string confidenceInWords(const cv::Detection& d)
{
    if (d.probability >= 0)
        return cv::format("%.0f%% likely to be right (calibrated probability; score %g)", 100 * d.probability, d.score);
    if (d.method != cv::RECOG3D_COMBINED)
        return cv::format("score %g (%s)", d.score, d.method == cv::RECOG3D_LOWE ? "Lowe's log10 odds" : "inliers");
    const bool strict = (d.support & cv::DETECTION_STRICT) != 0, lenient = (d.support & cv::DETECTION_LENIENT) != 0;
    return cv::format("%s (score %g; calibrate the model for a probability)",
                      strict && lenient ? "both verdicts: Lowe's model and the strict check"
                      : strict          ? "the strict check alone (homography or 3D-consistent planes)"
                                        : "Lowe's model alone (the lenient verdict)",
                      d.score);
}

//! One detection as a JSON object; view_image is "" for a view of a loaded model, probability -1 uncalibrated.
void writeDetection(cv::FileStorage& json, const cv::Detection& d, const std::string& viewImage)
{
    json << "{" << "label" << d.label << "view" << d.view << "view_image" << viewImage << "score" << d.score
         << "probability" << d.probability << "inliers" << d.numInliers << "transform" << std::vector<double>(
                d.transform.val, d.transform.val + 9) << "method" << methodName(d.method) << "verified_3d"
         << (int)(d.has3D && d.geometry.decision == cv::TWO_PLANE_CONSISTENT) << "}";
}

} // namespace

int main(int argc, char** argv)
{
    CommandLine cl(argc, argv, kKeys, "Recognize trained objects in query images (Hough recognition with 3D checks).");
    if (cl.exitCode >= 0)
        return cl.exitCode;
    const cv::CommandLineParser& parser = cl.parser;
    const std::vector<std::string> positional = cl.positional();
    const std::string modelPath = parser.get<std::string>("model"), outDir = parser.get<std::string>("out");
    const std::string addPath = parser.get<std::string>("add"), savePath = parser.get<std::string>("save");
    const std::string jsonPath = parser.get<std::string>("json");
    // A training set and queries; or a model and queries; or a model, views to add and --save.
    const size_t needed = modelPath.empty() ? 2 : !addPath.empty() && !savePath.empty() ? 0 : 1;
    if (positional.size() < needed || (!addPath.empty() && modelPath.empty()))
    {
        std::cerr << "error: give train.csv and queries, or --model and queries (--add goes with --model)" << std::endl;
        printUsage(parser);
        return 1;
    }
    // With --model every positional argument is a query; without, the first one is the training set.
    const std::vector<std::string> queries(positional.begin() + (modelPath.empty() ? 1 : 0), positional.end());
    try
    {
        if (!outDir.empty() && !cv::utils::fs::createDirectories(outDir))
            CV_Error(cv::Error::StsError, "cannot create the folder " + outDir);
        cv::Ptr<cv::HoughRecognizer> rec =
            modelPath.empty() ? cv::HoughRecognizer::create() : cv::HoughRecognizer::load(modelPath);
        if (modelPath.empty())
            rec->setMethod(methodFromName(parser.get<std::string>("method")));
        if (parser.has("index"))
            rec->getDatabase()->setIndex(parser.get<std::string>("index"));
        // A loaded model's own views have no image here: their entries stay empty.
        std::vector<View> views(rec->getDatabase()->getNumViews());
        std::vector<cv::Mat> viewImages(views.size());
        const std::vector<View> added = modelPath.empty() || !addPath.empty()
                                            ? readTrain(modelPath.empty() ? positional[0] : addPath)
                                            : std::vector<View>();
        const double addStart = nowMs();
        const std::vector<cv::Mat> addedImages = addViews(*rec, added);
        views.insert(views.end(), added.begin(), added.end());
        viewImages.insert(viewImages.end(), addedImages.begin(), addedImages.end());
        // A FAISS index grows in place: a model trained before stays trained.
        const bool rebuilt = !rec->getDatabase()->isTrained();
        if (rebuilt)
            rec->train();
        if (!addPath.empty())
            std::cout << "added " << added.size() << " view(s) in " << cv::format("%.0f", nowMs() - addStart)
                      << " ms, extraction included" << (rebuilt ? "; index rebuilt" : "; index grown") << std::endl;
        if (!savePath.empty())
        {
            rec->save(savePath);
            std::cout << "saved the model to " << savePath << std::endl;
        }
        cv::FileStorage json(".json", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
        json << "queries" << "[";
        for (size_t qi = 0; qi < queries.size(); qi++)
        {
            const cv::Mat query = cv::imread(queries[qi], cv::IMREAD_GRAYSCALE);
            if (query.empty())
                CV_Error(cv::Error::StsError, "cannot read query " + queries[qi]);
            std::vector<cv::KeyPoint> kps;
            cv::Mat desc;
            rec->getDatabase()->detectAndCompute(query, kps, desc);
            std::vector<cv::Detection> dets;
            rec->recognizeFeatures(kps, desc, query.size(), dets);
            std::cout << queries[qi] << ": " << dets.size() << " detection(s)" << std::endl;
            json << "{" << "image" << queries[qi] << "detections" << "[";
            for (size_t k = 0; k < dets.size(); k++)
            {
                const cv::Detection& d = dets[k];
                std::cout << "  " << d.label << "  view " << d.view << "  inliers " << d.numInliers
                          << (d.has3D && d.geometry.decision == cv::TWO_PLANE_CONSISTENT ? "  3D-verified" : "")
                          << "\n  " << confidenceInWords(d) << "\n  transform "
                          << cv::Mat(d.transform).reshape(1, 1) << std::endl;
                writeDetection(json, d, d.view < (int)views.size() ? views[d.view].path : std::string());
                if (outDir.empty())
                    continue;
                const std::string path = outDir + "/" + stem(queries[qi]) + "_" + std::to_string(k) + ".png";
                writeImage(path, drawDetection(query, kps, viewImages[d.view], *rec->getDatabase(), d));
                std::cout << "  wrote " << path << std::endl;
            }
            json << "]" << "}";
        }
        json << "]";
        const std::string text = json.releaseAndGetString();
        if (!jsonPath.empty())
        {
            writeTextFile(jsonPath, text);
            std::cout << "wrote " << jsonPath << std::endl;
        }
    }
    catch (const cv::Exception& e)
    {
        std::cerr << "error: " << e.err << std::endl;
        return 1;
    }
    return 0;
}
