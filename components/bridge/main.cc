// nrmc-bridge: see bridge.h.
#include "bridge/bridge.h"

int main(int argc, char** argv) { return nrmc::bridge::BridgeMain(argc, argv); }
