// mvio: monocular visual-inertial odometry (Forster et al., T-RO 2017). See README.md.
#include <exception>
#include <iostream>

#include <mvio/core/assert.h>
#include <mvio/core/error.h>

#include "commands.h"

int main(int argc, char** argv) {
  CLI::App app{"mvio: on-manifold IMU preintegration and visual-inertial odometry"};
  app.require_subcommand(1);
  int exit_code = 0;
  mvio::app::addRunCommand(app, &exit_code);
  mvio::app::addPreintegrateCommand(app, &exit_code);
  mvio::app::addExperimentCommand(app, &exit_code);
  mvio::app::addSimulateCommand(app, &exit_code);
  mvio::app::addEvalCommand(app, &exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);  // prints the message
    return 2;     // bad command-line input, like any other bad input
  } catch (const mvio::InputError& e) {
    std::cerr << "mvio: error: " << e.what() << '\n';
    return 2;
  } catch (const mvio::InvariantError& e) {
    std::cerr << "mvio: internal error (please report): " << e.what() << '\n';
    return 70;
  } catch (const std::exception& e) {
    std::cerr << "mvio: error: " << e.what() << '\n';
    return 1;
  }
  return exit_code;
}
