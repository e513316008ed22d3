// example_recog3d_recognize: train on views, recognize objects in query images,
// print the detections, write annotated images and (optionally) JSON.
#include <opencv2/recog3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/core/utils/filesystem.hpp>

#include "sample_common.hpp"

#include <fstream>
#include <iostream>
#include <sstream>

namespace {

using namespace recog3d_samples;

const char* kKeys =
    "{help h usage ? |      | print this help }"
    "{json           |      | write the detections as JSON to this file }"
    "{out            |      | folder for annotated PNG images (created) }"
    "{method         | combined | combined (default), lowe, homography or homography3d (not with --model) }"
    "{save           |      | save the trained model to this file (.yml, .json, .xml, optionally .gz) }"
    "{model          |      | query this saved model instead of training: every image given is a query }"
    "{@train         |      | train.csv (image,label) or one image (label = file stem) }"
    "{@queries       |      | query images (one or more) }";

cv::Mat annotate(const cv::Mat& query, const cv::Mat& view, cv::Size viewSize, const std::vector<cv::KeyPoint>& viewKps,
                 const std::vector<cv::KeyPoint>& queryKps, const cv::Detection& d)
{
    cv::Mat canvas;
    if (view.empty())  // a saved model holds no images: the view's outline in the query alone
    {
        cv::cvtColor(query, canvas, cv::COLOR_GRAY2BGR);
        drawOutline(canvas, viewSize, d, cv::Scalar(0, 0, 255));
        return canvas;
    }
    std::vector<cv::DMatch> shown;
    for (const cv::DMatch& m : d.inliers)
        shown.push_back(cv::DMatch(m.queryIdx, m.trainIdx, m.distance));
    // drawMatches draws image 1 left: the query; image 2 right: the view.
    cv::drawMatches(query, queryKps, view, viewKps, shown, canvas, cv::Scalar(0, 255, 0), cv::Scalar::all(-1),
                    std::vector<char>(), cv::DrawMatchesFlags::NOT_DRAW_SINGLE_POINTS);
    drawOutline(canvas, view.size(), d, cv::Scalar(0, 0, 255));
    return canvas;
}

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

} // namespace

int main(int argc, char** argv)
{
    ArgvWithValues args;
    if (!args.parse(argc, argv, kKeys))
        return 1;
    argc = args.argc();  // later code reads argv too: let it see the --key=value form
    argv = args.argv();
    cv::CommandLineParser parser(argc, argv, kKeys);
    parser.about("Recognize trained objects in query images (Lowe's Hough recognition with 3D constraints).");
    if (parser.has("help") || argc < 3)
    {
        printUsage(parser);
        return argc < 3 && !parser.has("help") ? 1 : 0;
    }
    const std::string method = parser.get<std::string>("method");
    const std::string modelPath = parser.get<std::string>("model"), savePath = parser.get<std::string>("save");
    const std::string train = modelPath.empty() ? parser.get<std::string>("@train") : std::string();
    const std::string jsonPath = parser.get<std::string>("json");
    const std::string outDir = parser.get<std::string>("out");
    if (!outDir.empty() && !cv::utils::fs::createDirectories(outDir))
    {
        std::cerr << "cannot create the folder " << outDir << std::endl;
        return 1;
    }
    std::vector<std::string> queries;
    for (int i = 1; i < argc; i++)
    {
        const std::string a = argv[i];
        if (a.rfind("-", 0) == 0 || a == train)
            continue;
        queries.push_back(a);
    }
    if (queries.empty())
    {
        std::cerr << "no query images given" << std::endl;
        return 1;
    }

    cv::Ptr<cv::HoughRecognizer> rec;
    std::vector<View> views;
    std::vector<cv::Mat> viewImages;
    try
    {
        if (!modelPath.empty())
            rec = cv::HoughRecognizer::load(modelPath);
        else
        {
            rec = cv::HoughRecognizer::create();
            const int methodId = methodFromName(method);
            if (methodId < 0)
            {
                std::cerr << "unknown --method " << method << std::endl;
                return 1;
            }
            rec->setMethod(methodId);
            views = readTrain(train);
            for (const View& v : views)
            {
                viewImages.push_back(cv::imread(v.path, cv::IMREAD_GRAYSCALE));
                if (viewImages.back().empty())
                {
                    std::cerr << "cannot read training view " << v.path << std::endl;
                    return 1;
                }
                rec->addView(viewImages.back(), v.label);
            }
            rec->train();
        }
        if (!savePath.empty())
        {
            rec->save(savePath);
            std::cout << "saved the model to " << savePath << std::endl;
        }
    }
    catch (const cv::Exception& e)
    {
        std::cerr << "error: " << e.what() << std::endl;
        return 1;
    }

    std::ostringstream json;
    json << "{\"queries\": [";
    for (size_t qi = 0; qi < queries.size(); qi++)
    {
        cv::Mat query = cv::imread(queries[qi], cv::IMREAD_GRAYSCALE);
        if (query.empty())
        {
            std::cerr << "cannot read query " << queries[qi] << std::endl;
            return 1;
        }
        std::vector<cv::KeyPoint> kps;
        cv::Mat desc;
        rec->getDatabase()->detectAndCompute(query, kps, desc);
        std::vector<cv::Detection> dets;
        rec->recognizeFeatures(kps, desc, query.size(), dets);
        std::cout << queries[qi] << ": " << dets.size() << " detection(s)" << std::endl;
        json << (qi ? ", " : "") << "{\"image\": \"" << jsonEscape(queries[qi]) << "\", \"detections\": [";
        for (size_t k = 0; k < dets.size(); k++)
        {
            const cv::Detection& d = dets[k];
            const bool verified3d = d.has3D && d.geometry.decision == cv::TWO_PLANE_CONSISTENT;
            std::cout << "  " << d.label << "  view " << d.view << "  inliers " << d.numInliers
                      << (verified3d ? "  3D-verified" : "") << std::endl
                      << "  " << confidenceInWords(d) << std::endl;
            std::cout << "  transform " << cv::Mat(d.transform).reshape(1, 1) << std::endl;
            json << (k ? ", " : "") << "{\"label\": \"" << jsonEscape(d.label) << "\", \"view\": " << d.view
                 << ", \"view_image\": " << (views.empty() ? "null" : "\"" + jsonEscape(views[d.view].path) + "\"")
                 << ", \"score\": " << d.score
                 << ", \"probability\": " << (d.probability >= 0 ? std::to_string(d.probability) : "null")
                 << ", \"inliers\": " << d.numInliers << ", \"transform\": [";
            for (int i = 0; i < 9; i++)
                json << (i ? ", " : "") << d.transform.val[i];
            json << "], \"method\": \"" << methodName(d.method) << "\", \"verified_3d\": "
                 << (d.has3D && d.geometry.decision == cv::TWO_PLANE_CONSISTENT ? "true" : "false") << "}";
            if (!outDir.empty())
            {
                const std::string path = outDir + "/" + stem(queries[qi]) + "_" + std::to_string(k) + ".png";
                const cv::Mat view = viewImages.empty() ? cv::Mat() : viewImages[d.view];
                const cv::Ptr<cv::ViewDatabase> db = rec->getDatabase();
                if (!cv::imwrite(path, annotate(query, view, db->viewSizes()[d.view], db->viewKeypoints()[d.view], kps,
                                                d)))
                {
                    std::cerr << "cannot write " << path << std::endl;
                    return 1;
                }
                std::cout << "  wrote " << path << std::endl;
            }
        }
        json << "]}";
    }
    json << "]}";
    if (!jsonPath.empty())
    {
        std::ofstream out(jsonPath);
        out << json.str() << std::endl;
        if (!out)
        {
            std::cerr << "cannot write " << jsonPath << std::endl;
            return 1;
        }
        std::cout << "wrote " << jsonPath << std::endl;
    }
    return 0;
}
