#pragma once
// One entry point per `stevedore` subcommand. Each takes the arguments after the subcommand
// name and returns the process exit code: 0 success, 2 bad usage or bad input (one line on
// stderr saying what and where), 1 an internal failure.

namespace stevedore::cli {

int RunInfo(int argc, char** argv);
int RunSimulate(int argc, char** argv);
int RunDetect(int argc, char** argv);
int RunDemo(int argc, char** argv);
int RunEval(int argc, char** argv);
int RunLms4000Decode(int argc, char** argv);
int RunLms4000Emulator(int argc, char** argv);
int RunSegment(int argc, char** argv);
int RunPlcMap(int argc, char** argv);
int RunPlcSim(int argc, char** argv);
int RunReplay(int argc, char** argv);
int RunRecordInfo(int argc, char** argv);

}  // namespace stevedore::cli
