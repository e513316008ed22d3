// example_recog3d_video: a webcam-style loop. Recognizes the trained objects in every frame of a video file
// or camera, draws them with the time per frame, prints one line per frame and a summary. Train on images
// (train.csv or one image), or on a region of a frame of the video (--roi), as one points a camera at an object.
#include <opencv2/recog3d.hpp>
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "sample_common.hpp"

#include <algorithm>
#include <cstdio>
#include <iostream>

namespace {

using namespace recog3d_samples;

const char* kKeys =
    "{help h usage ? |      | print this help }"
    "{video          | 0    | video file, or a camera index }"
    "{roi            |      | train on this region x,y,w,h of frame --train-frame instead of images }"
    "{train-frame    | 0    | frame of the video that --roi is taken from }"
    "{method         | combined | combined (default), lowe, homography or homography3d }"
    "{out            |      | write the annotated frames to this video file (MJPG) }"
    "{start          | 0    | first frame to recognize in (earlier frames are read and skipped) }"
    "{max-frames     | 0    | stop after this many frames (0: to the end) }"
    "{show           | 0    | show the frames in a window (q or Esc stops) }"
    "{@train         |      | train.csv (image,label) or one image, when --roi is not given }";

//! A camera index ("0", "1", ...) rather than a file name.
bool isCameraIndex(const std::string& source)
{
    return !source.empty() && source.find_first_not_of("0123456789") == std::string::npos;
}

cv::VideoCapture openVideo(const std::string& source)
{
    cv::VideoCapture cap;
    if (isCameraIndex(source) ? cap.open(std::stoi(source)) : cap.open(source))
        return cap;
    CV_Error(cv::Error::StsError, "cannot open video " + source);
}

//! A copy of the frame in BGR, to draw on (recognition takes 1, 3 or 4 channels).
cv::Mat toBgr(const cv::Mat& frame)
{
    cv::Mat bgr = frame.clone();
    if (frame.channels() != 3)
        cv::cvtColor(frame, bgr, frame.channels() == 1 ? cv::COLOR_GRAY2BGR : cv::COLOR_BGRA2BGR);
    return bgr;
}

} // namespace

int main(int argc, char** argv)
{
    CommandLine cl(argc, argv, kKeys, "Recognize trained objects frame by frame in a video file or camera stream.");
    if (cl.exitCode >= 0)
        return cl.exitCode;
    const cv::CommandLineParser& parser = cl.parser;
    try
    {
        const std::string source = parser.get<std::string>("video");
        cv::Ptr<cv::HoughRecognizer> rec = cv::HoughRecognizer::create();
        rec->setMethod(methodFromName(parser.get<std::string>("method")));
        cv::VideoCapture cap = openVideo(source);
        if (!parser.get<std::string>("roi").empty())
        {
            const std::string roiText = parser.get<std::string>("roi");
            cv::Rect roi;
            if (std::sscanf(roiText.c_str(), "%d,%d,%d,%d", &roi.x, &roi.y, &roi.width, &roi.height) != 4 ||
                roi.empty())
                CV_Error(cv::Error::StsBadArg, "--roi must be x,y,w,h with positive w and h, not " + roiText);
            const int trainFrame = parser.get<int>("train-frame");
            cv::Mat frame;
            for (int i = 0; i <= trainFrame; i++)
                if (!cap.read(frame))
                    CV_Error(cv::Error::StsError, "the video has no frame " + std::to_string(trainFrame));
            if ((roi & cv::Rect(0, 0, frame.cols, frame.rows)) != roi)
                CV_Error(cv::Error::StsBadArg, "--roi lies outside the frame");
            rec->addView(frame(roi).clone(), "object");
            std::cout << "trained on frame " << trainFrame << ", region " << roi << "\n";
            // A file plays again from the start; a camera goes on.
            if (!isCameraIndex(source))
                cap = openVideo(source);
        }
        else if (parser.get<std::string>("@train").empty())
            CV_Error(cv::Error::StsBadArg, "give training images or --roi (see --help)");
        else
            addViews(*rec, readTrain(parser.get<std::string>("@train")));
        rec->train();
        const int maxFrames = parser.get<int>("max-frames"), start = std::max(0, parser.get<int>("start"));
        const std::string outPath = parser.get<std::string>("out");
        const bool show = parser.get<int>("show") != 0;
        const double fps = cap.get(cv::CAP_PROP_FPS);
        cv::VideoWriter writer;
        std::vector<double> times;
        int framesWithDetection = 0;
        cv::Mat frame;
        for (int n = 0; n < start; n++)
            if (!cap.read(frame))
                CV_Error(cv::Error::StsError, "the video has no frame " + std::to_string(start));
        for (int n = start; (maxFrames <= 0 || n < start + maxFrames) && cap.read(frame); n++)
        {
            const double t0 = nowMs();
            std::vector<cv::Detection> dets;
            rec->recognize(frame, dets);
            const double ms = nowMs() - t0;
            times.push_back(ms);
            framesWithDetection += !dets.empty();
            cv::Mat canvas = toBgr(frame);
            std::printf("frame %d: %.1f ms, %d detection(s)", n, ms, (int)dets.size());
            for (const cv::Detection& d : dets)
            {
                std::printf(" [%s, score %.1f, %d inliers%s]", d.label.c_str(), d.score, d.numInliers,
                            d.has3D && d.geometry.decision == cv::TWO_PLANE_CONSISTENT ? ", 3D-verified" : "");
                drawOutline(canvas, rec->getDatabase()->viewSizes()[d.view], d, cv::Scalar(0, 0, 255));
            }
            std::printf("\n");
            cv::putText(canvas, cv::format("frame %d  %.1f ms", n, ms), cv::Point(10, 25), cv::FONT_HERSHEY_SIMPLEX,
                        0.7, cv::Scalar(0, 255, 0), 2);
            if (!outPath.empty() && !writer.isOpened() &&
                !writer.open(outPath, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps > 0 ? fps : 25., canvas.size()))
                CV_Error(cv::Error::StsError, "cannot write video " + outPath);
            if (writer.isOpened())
                writer.write(canvas);
            if (show)
                cv::imshow("recog3d", canvas);
            const int key = show ? cv::waitKey(1) & 0xff : -1;
            if (key == 'q' || key == 27)
                break;
        }
        if (times.empty())
            CV_Error(cv::Error::StsError, "no frames read from " + source);
        writer.release();
        std::ifstream written(outPath, std::ios::binary | std::ios::ate);
        if (!outPath.empty() && (!written || written.tellg() <= 0))
            CV_Error(cv::Error::StsError, "cannot write video " + outPath);
        std::sort(times.begin(), times.end());
        std::printf("%d frames, %d with a detection; time per frame: median %.1f ms, max %.1f ms\n",
                    (int)times.size(), framesWithDetection, times[times.size() / 2], times.back());
    }
    catch (const cv::Exception& e)
    {
        std::cerr << "error: " << e.err << "\n";
        return 1;
    }
    return 0;
}
