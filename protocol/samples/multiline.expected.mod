MODULE MultiLine
  PROC main()
    ! one statement over five lines, with a comment inside
    MoveAbsJ [[ 31.4713, -12.2846, 18.0201,
                 -4.6006, 62.7031, 97.1535 ], ! robot axes
              [ 9E9, 9E9, 9E9, 9E9, 9E9, 9E9 ]],
             v300,
             z20, tool0;
    ! a wait, then a move whose arguments each take a line
    WaitTime 0.5;
    MoveAbsJ [[-15.0172,39.9347,-19.9245,9.8339,34.9146,-44.9246],[9E9,9E9,9E9,9E9,9E9,9E9]],
      v300,
      fine,
      tool0;
  ENDPROC
ENDMODULE
