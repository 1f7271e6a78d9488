/* fmcc_trajectory.h: the header and the binary64 rows of the trajectory
 * format (docs/trajectory-format.md), read back byte for byte. */
#include "check.h"
#include "fmcc_trajectory.h"

#include <string.h>

int main(void)
{
    static const char *const columns[2] = {"t", "x:a"};
    const double rows[2][2] = {{0.0, 1.5}, {0.001, -2.25}};
    char line[128], expected[128];
    double values[4];
    FILE *file = fmcc_trajectory_open("trajectory_test.bin", "function_modes", columns, 2);
    CHECK(file != NULL, "opened");
    fmcc_trajectory_row(file, rows[0], 2);
    fmcc_trajectory_row(file, rows[1], 2);
    CHECK(fmcc_trajectory_close(file) == 0, "closed without an error");
    file = fopen("trajectory_test.bin", "rb");
    CHECK(file != NULL && fgets(line, sizeof line, file) && strcmp(line, "fmcc-trajectory 1\n") == 0, "magic");
    CHECK(fgets(line, sizeof line, file) && strcmp(line, "scheme function_modes\n") == 0, "scheme");
    sprintf(expected, "byteorder %s\n", fmcc_byteorder());
    CHECK(fgets(line, sizeof line, file) && strcmp(line, expected) == 0, "byte order");
    CHECK(fgets(line, sizeof line, file) && strcmp(line, "columns 2 t x:a\n") == 0, "columns");
    CHECK(fgets(line, sizeof line, file) && strcmp(line, "data\n") == 0, "data");
    CHECK(fread(values, sizeof values[0], 4, file) == 4, "four values");
    CHECK(values[0] == 0.0 && values[1] == 1.5 && values[2] == 0.001 && values[3] == -2.25, "as written");
    CHECK(fread(values, 1, 1, file) == 0, "nothing after the rows");
    fclose(file);
    remove("trajectory_test.bin");
    return CHECK_SUMMARY();
}
