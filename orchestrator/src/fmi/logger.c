/* The FMI 2.0 logger callback handed to FMUs. It is variadic (printf-style), which Rust cannot
 * define, so these few lines format the message with vsnprintf and forward the finished text,
 * with the instance name, status and category, to the Rust function hess_fmi2_log_forward
 * (src/fmi/logger.rs). componentEnvironment is passed through unchanged: it points at the
 * instance's Rust-side log sink. Also the calloc/free memory callbacks. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2FunctionTypes.h"

void hess_fmi2_log_forward(fmi2ComponentEnvironment env, fmi2String instance_name,
                           fmi2Status status, fmi2String category, fmi2String message);

void hess_fmi2_logger(fmi2ComponentEnvironment env, fmi2String instance_name, fmi2Status status,
                      fmi2String category, fmi2String message, ...) {
    char small[1024];
    va_list args;
    int needed;
    char *large;

    if (message == NULL) {
        hess_fmi2_log_forward(env, instance_name, status, category, "");
        return;
    }
    va_start(args, message);
    needed = vsnprintf(small, sizeof small, message, args);
    va_end(args);
    if (needed < 0) { /* unusable format: pass the raw text rather than nothing */
        hess_fmi2_log_forward(env, instance_name, status, category, message);
        return;
    }
    if ((size_t)needed < sizeof small) {
        hess_fmi2_log_forward(env, instance_name, status, category, small);
        return;
    }
    large = malloc((size_t)needed + 1);
    if (large == NULL) { /* out of memory: the truncated text is better than nothing */
        hess_fmi2_log_forward(env, instance_name, status, category, small);
        return;
    }
    va_start(args, message);
    vsnprintf(large, (size_t)needed + 1, message, args);
    va_end(args);
    hess_fmi2_log_forward(env, instance_name, status, category, large);
    free(large);
}

void *hess_fmi2_allocate_memory(size_t nobj, size_t size) { return calloc(nobj, size); }

void hess_fmi2_free_memory(void *obj) { free(obj); }
