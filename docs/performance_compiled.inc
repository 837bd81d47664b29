.. Written by scripts/make_compiled_performance.py from benchmarks/compiled.json;
   do not edit by hand.

One run of ``fei2012``, 20 time units (s; ratio = fused / compiled):

==================  =====  ========  =====  ======  ===============
case                fused  compiled  ratio  target  straightforward
==================  =====  ========  =====  ======  ===============
sliding-nominal     1.84   0.108     17.0   15      11.8           
adaptive-nominal    0.26   0.0103    25.2   15      1.39           
sliding-disturbed   3.96   0.245     16.2   10      43.3           
adaptive-disturbed  1.26   0.0892    14.2   10      15.5           
==================  =====  ========  =====  ======  ===============

First compiled run of each law in a fresh process (s): empty numba cache adaptive 16.4, sliding 20.9, composite 30.7; cached adaptive 0.34, sliding 0.08, composite 0.13.

======================================================  =====  ========  ========================================
study                                                   fused  compiled  ratio                                   
======================================================  =====  ========  ========================================
gyroctl simulate, sliding, 60 units, whole process (s)  15.61  3.83      straightforward 120.74: 31.5x (target 8)
Monte Carlo, sliding disturbed, 2 processes (runs/s)    0.193  2.777     14.4x (target 15)                       
design search, 142 runs of 100 units (s)                549.6  37.9      14.5x (target 10), same designs: True   
======================================================  =====  ========  ========================================

The machine's load average (1 minute) before and after each part of the benchmark, for the other work on the shared machine: compile s 6.2 to 5.7; single 5.7 to 6.7; monte carlo 6.7 to 6.8; profile 6.8 to 6.8; design search 6.8 to 5.1; scaling 5.1 to 5.6; process 5.6 to 4.4 (2 cores).

Where a compiled run's time goes (sliding-nominal, 20 units, ``odeint`` alone 0.131 s): 20876 right-hand sides x 2.48 us = 0.052 s (each call crosses from Fortran through Python into compiled code), 2470 Jacobians x 4.91 us = 0.012 s, LSODA itself and the crossings 0.067 s (in detail: ``benchmarks/PROFILE.md``).

Where a compiled run's time goes (adaptive-nominal, 20 units, ``odeint`` alone 0.012 s): 3029 right-hand sides x 1.91 us = 0.006 s (each call crosses from Fortran through Python into compiled code), 262 Jacobians x 3.30 us = 0.001 s, LSODA itself and the crossings 0.005 s (in detail: ``benchmarks/PROFILE.md``).

Time per run against the horizon (sliding, nominal) and against the number of hold intervals (sliding, disturbed, 20 units), and Monte Carlo throughput against the number of worker processes (sliding, disturbed, 20 units):

===  =========  ============  ==================
T    fused (s)  compiled (s)  compiled floor (s)
===  =========  ============  ==================
10   1.23       0.0561        0.0572            
20   2.59       0.123         0.119             
50   4.98       0.24          0.238             
100  -          0.414         0.44              
200  -          0.71          0.744             
===  =========  ============  ==================

==============  =========  ============  ==================
hold intervals  fused (s)  compiled (s)  compiled floor (s)
==============  =========  ============  ==================
10              2.3        0.123         0.146             
20              2.93       0.129         0.147             
40              3.42       0.134         0.123             
100             3.3        0.176         0.178             
200             4.42       0.253         0.218             
400             6.51       0.343         0.332             
==============  =========  ============  ==================

The compiled floor is the compiled engine's solver calls alone, timed the same way (best of the same repeats, the same runs): ``odeint`` over each segment with the compiled right-hand side and Jacobian, the segments and their parameter vectors prepared before the clock starts. It leaves out what the engine does in Python around each segment (the parameter vector, the divergence verdict, the output signals, the result); it keeps LSODA and each call's crossing from Fortran into the kernels.

=======  ==============  =================
workers  fused (runs/s)  compiled (runs/s)
=======  ==============  =================
1        0.177           2.2              
2        0.185           1.51             
=======  ==============  =================

.. figure:: _static/performance/compiled_scaling.png
   :width: 100%

   Log-log: seconds per run against T and against the number of hold intervals, runs per second against workers; the dashed line is the compiled floor (above); the dotted lines grow in proportion (slope 1) from the compiled engine's first point.
