/* fuzz_map.c - the map parser on arbitrary bytes: never crashes, and a map
 * it accepts is self-consistent. */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#include "sim_map.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static sim_map_t map;
    sim_map_error_t err;
    if (size > SIM_MAP_MAX_TEXT) { return 0; }
    if (sim_map_parse((const char *)data, size, "fuzz.map", &map, &err) == SIM_MAP_OK) {
        int cells = sim_map_cells(&map);
        if (map.width < 1 || map.height < 1 || map.width > SIM_MAP_MAX_SIDE || map.height > SIM_MAP_MAX_SIDE) { abort(); }
        if (map.num_robots < 2 || map.num_robots > APQ_MAX_ROBOTS) { abort(); }
        for (int r = map.num_robots; r < APQ_MAX_ROBOTS; r++) {
            if (map.start[r] != 0 || map.goal[r] != 0) { abort(); }
        }
        for (int r = 0; r < map.num_robots; r++) {
            if (map.start[r] >= cells || map.goal[r] >= cells || map.wall[map.start[r]] || map.wall[map.goal[r]]) {
                abort();
            }
            if (sim_map_shortest(&map, r) < 0) { abort(); }
        }
    } else if (err.message[0] == '\0') {
        abort(); /* every refusal says why */
    }
    return 0;
}
