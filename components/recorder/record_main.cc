// nrmc-record: see recorder.h (recording) and inspect.h (`nrmc-record inspect FILE`).
#include "recorder/recorder.h"

int main(int argc, char** argv) { return nrmc::recorder::RecordMain(argc, argv); }
