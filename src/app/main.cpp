#include "cli.hpp"

int main(int argc, char** argv) { return simffd::app::run_cli(argc, argv); }
