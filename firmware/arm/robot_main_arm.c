/* robot_main_arm.c - the robot images' entry (startup.c calls main): the
 * robot loop of firmware/robot_fw.c over the image's port. */
#include "port.h"

int main(void)
{
    return robot_fw_run();
}
