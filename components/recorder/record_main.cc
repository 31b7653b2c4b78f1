// nrmc-record: see recorder.h (recording), inspect.h (`nrmc-record inspect FILE`)
// and video.h (`nrmc-record video RUN.mcap OUT.mp4`).
#include <string>
#include <vector>

#include "recorder/recorder.h"
#include "recorder/video.h"

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "video")
    return nrmc::recorder::VideoMain(std::vector<std::string>(argv + 2, argv + argc));
  return nrmc::recorder::RecordMain(argc, argv);
}
