MODULE InlineSpeed
  CONST jointtarget jWeldEnd := [[21.9916,32.9705,-10.9605,43.9890,-55.0876,65.9178],[9E9,9E9,9E9,9E9,9E9,9E9]];
  PROC main()
    ! the second [...] is a speeddata, not a target
    MoveAbsJ jWeldEnd, [120,500,5000,1000], fine, tool0;
    MoveAbsJ [[-22.0340,32.9490,11.0290,-44.1331,54.9715,-65.9467],[9E9,9E9,9E9,9E9,9E9,9E9]], [120,500,5000,1000], z5, tool0;
  ENDPROC
ENDMODULE
