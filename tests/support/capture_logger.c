/* FMI 2.0 logger for the tests: formats the message with vsnprintf and hands it to Rust. */
#include <stdarg.h>
#include <stdio.h>
#include "fmi2Functions.h"

extern void e2e_record_log(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                           fmi2String category, const char *message);

void e2e_capture_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                        fmi2String category, fmi2String message, ...) {
    char buffer[4096];
    va_list args;
    va_start(args, message);
    vsnprintf(buffer, sizeof buffer, message, args);
    va_end(args);
    e2e_record_log(env, instance, status, category, buffer);
}
