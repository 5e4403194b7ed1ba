## Time stamped drive command for robots with Ackermann steering.
#  $Id$

std_msgs/Header  header
AckermannDrive   drive
