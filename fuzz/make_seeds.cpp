// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Writes the seed corpus of the fuzz targets into fuzz/corpus/ (committed): seeded
// random byte strings. For fuzz_model_load they are its damage decisions (mostly
// "keep"), so the all-zero seed is the intact model.
//   fuzz_make_seeds <repo>/fuzz/corpus
#include <opencv2/core.hpp>

#include <fstream>
#include <iostream>

int main(int argc, char** argv)
{
    if (argc != 2)
    {
        std::cerr << "usage: fuzz_make_seeds <corpus folder>" << std::endl;
        return 2;
    }
    const std::string dir = argv[1];
    cv::RNG rng(20261213);
    std::ofstream(dir + "/model_load/intact", std::ios::binary).write("\0\0\0\0", 4);
    for (const char* target : { "model_load", "verifier", "two_plane" })
        for (int k = 0; k < 4; k++)
        {
            std::vector<unsigned char> bytes(256 << k);
            for (unsigned char& b : bytes)
                b = (unsigned char)rng.uniform(0, 256);
            std::ofstream(dir + "/" + target + "/random" + std::to_string(k), std::ios::binary)
                .write(reinterpret_cast<const char*>(bytes.data()), (std::streamsize)bytes.size());
        }
    std::cout << "wrote seeds under " << dir << std::endl;
    return 0;
}
