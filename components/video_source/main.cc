// video-source: see video_source_node.h.
#include "video_source/video_source_node.h"

int main(int argc, char** argv) {
  return nrmc::runtime::ComponentMain<nrmc::video_source::VideoSourceNode>(argc, argv);
}
